//! The checkers of the plot tests' outputs: PNG structure (signature,
//! chunk CRCs, IHDR, IDAT, IEND), well-formed SVG/XML, and that every link
//! of a report exists.

use std::path::Path;

/// CRC-32 (ISO 3309, polynomial 0xEDB88320).
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Walks a PNG's chunks: signature, every CRC, IHDR first (8-bit RGB),
/// at least one IDAT, IEND last. Returns (width, height).
pub(super) fn png_size(b: &[u8]) -> Result<(u32, u32), String> {
    if b.len() < 8 || &b[..8] != b"\x89PNG\r\n\x1a\n" {
        return Err("not a PNG signature".into());
    }
    let (mut at, mut kinds, mut size) = (8usize, Vec::new(), None);
    while at < b.len() {
        if at + 12 > b.len() {
            return Err("truncated chunk".into());
        }
        let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        if at + 12 + len > b.len() {
            return Err("truncated chunk body".into());
        }
        let body = &b[at + 4..at + 8 + len];
        let crc = u32::from_be_bytes(b[at + 8 + len..at + 12 + len].try_into().unwrap());
        if crc32(body) != crc {
            return Err(format!(
                "bad CRC in {:?}",
                String::from_utf8_lossy(&body[..4])
            ));
        }
        if &body[..4] == b"IHDR" {
            let d = &body[4..];
            if (d[8], d[9]) != (8, 2) {
                return Err("not 8-bit RGB".into());
            }
            size = Some((
                u32::from_be_bytes(d[0..4].try_into().unwrap()),
                u32::from_be_bytes(d[4..8].try_into().unwrap()),
            ));
        }
        kinds.push(String::from_utf8_lossy(&body[..4]).into_owned());
        at += 12 + len;
    }
    if kinds.first().map(String::as_str) != Some("IHDR")
        || kinds.last().map(String::as_str) != Some("IEND")
        || !kinds.iter().any(|k| k == "IDAT")
    {
        return Err(format!("bad chunk order {kinds:?}"));
    }
    size.ok_or_else(|| "no IHDR".into())
}

/// Checks that tags balance (start/end/self-closing; comments, `<?…?>`
/// and `<!…>` skipped) and that there is exactly one root element.
/// Returns the root's `width`/`height` attributes when present.
pub(super) fn well_formed(xml: &str) -> Result<Option<(u32, u32)>, String> {
    let mut stack: Vec<String> = Vec::new();
    let (mut roots, mut size, mut rest) = (0, None, xml);
    while let Some(p) = rest.find('<') {
        rest = &rest[p..];
        if rest.starts_with("<!--") {
            let e = rest.find("-->").ok_or("unterminated comment")?;
            rest = &rest[e + 3..];
            continue;
        }
        let e = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..e];
        rest = &rest[e + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        if stack.is_empty() {
            roots += 1;
            let attr = |a: &str| -> Option<u32> {
                let k = tag.find(&format!(" {a}=\""))? + a.len() + 3;
                tag[k..]
                    .split('"')
                    .next()?
                    .trim_end_matches("px")
                    .parse()
                    .ok()
            };
            size = attr("width").zip(attr("height"));
        }
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(size)
}

/// Every relative `src="…"`/`href="…"` (HTML) or `](…)` (Markdown) target
/// of `text` exists relative to `base`. Returns the targets.
pub(super) fn links_exist(text: &str, base: &Path) -> Result<Vec<String>, String> {
    let mut targets = Vec::new();
    for pat in ["src=\"", "href=\"", "]("] {
        let close = if pat == "](" { ')' } else { '"' };
        for (k, _) in text.match_indices(pat) {
            let t: String = text[k + pat.len()..]
                .chars()
                .take_while(|&c| c != close)
                .collect();
            if t.starts_with('#') || t.contains("://") {
                continue;
            }
            let decoded = percent_decode(&t);
            if !base.join(&decoded).exists() {
                return Err(format!("{t} does not exist under {}", base.display()));
            }
            targets.push(t);
        }
    }
    Ok(targets)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let (mut out, mut i) = (Vec::new(), 0);
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) = u8::from_str_radix(&s[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
