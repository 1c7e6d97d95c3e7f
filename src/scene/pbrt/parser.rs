//! Parser of the pbrt-v4 scene format: groups tokens into directives, each
//! with its positional arguments (leading strings, then numbers) and its
//! typed parameter list (`"type name" value` or `"type name" [values]`).
//! Parameter values are checked against their declared type here; the
//! loader looks parameters up by name, and whatever it never looked up is
//! reported as ignored.

use std::cell::Cell;

use anyhow::{bail, Result};

use super::lexer::{Loc, Tok, Token};
use crate::math::Vec3;

/// Parameter values, by declared type.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Num(Vec<f64>),
    Str(Vec<String>),
    Bool(Vec<bool>),
}

#[derive(Debug)]
pub struct Param {
    pub ty: String,
    pub name: String,
    pub values: Values,
    pub loc: Loc,
    used: Cell<bool>,
}

impl Param {
    /// `"type name"` as written.
    pub fn decl(&self) -> String {
        format!("{} {}", self.ty, self.name)
    }
}

/// One directive: `Name "positional" ... numbers ... params`.
#[derive(Debug)]
pub struct Directive {
    pub name: String,
    pub loc: Loc,
    pub strings: Vec<String>,
    pub numbers: Vec<f64>,
    pub params: Params,
}

#[derive(Debug, Default)]
pub struct Params(pub Vec<Param>);

/// Number of leading positional strings each directive takes (None: any
/// number, for `MediumInterface`). Unknown directives are errors.
fn positional_strings(name: &str) -> Option<Option<usize>> {
    Some(match name {
        "Shape" | "Material" | "MakeNamedMaterial" | "NamedMaterial" | "AreaLightSource"
        | "LightSource" | "Film" | "Camera" | "Sampler" | "Integrator" | "PixelFilter"
        | "Accelerator" | "Include" | "Import" | "ObjectBegin" | "ObjectInstance"
        | "CoordinateSystem" | "CoordSysTransform" | "ColorSpace" | "MakeNamedMedium"
        | "Attribute" => Some(1),
        "Texture" => Some(3),
        "Option" => Some(0),
        "MediumInterface" => None,
        "WorldBegin" | "WorldEnd" | "AttributeBegin" | "AttributeEnd" | "TransformBegin"
        | "TransformEnd" | "ObjectEnd" | "ReverseOrientation" | "Identity" | "Translate"
        | "Scale" | "Rotate" | "LookAt" | "Transform" | "ConcatTransform" => Some(0),
        _ => return None,
    })
}

/// A value item after the directive name: a scalar or a bracketed list.
enum Item {
    Str(String, Loc),
    Num(f64, Loc),
    Bool(bool, Loc),
    List(Vec<Tok>, Loc),
}

impl Item {
    fn loc(&self) -> &Loc {
        match self {
            Item::Str(_, l) | Item::Num(_, l) | Item::Bool(_, l) | Item::List(_, l) => l,
        }
    }
    fn toks(self) -> Vec<Tok> {
        match self {
            Item::Str(s, _) => vec![Tok::Str(s)],
            Item::Num(v, _) => vec![Tok::Num(v)],
            Item::Bool(b, _) => vec![Tok::Bool(b)],
            Item::List(t, _) => t,
        }
    }
}

/// Groups `tokens` into directives.
pub fn parse(tokens: Vec<Token>) -> Result<Vec<Directive>> {
    let mut out = Vec::new();
    let mut it = tokens.into_iter().peekable();
    while let Some(t) = it.next() {
        let Tok::Ident(name) = t.tok else {
            bail!(
                "{}: expected a directive, found {}",
                t.loc,
                describe(&t.tok)
            );
        };
        if name == "ActiveTransform" || name == "TransformTimes" {
            bail!(
                "{}: {name} is not supported (mislab renders no motion blur)",
                t.loc
            );
        }
        let Some(npos) = positional_strings(&name) else {
            bail!("{}: unknown directive '{name}'", t.loc);
        };
        // Collect the items up to the next directive.
        let mut items = Vec::new();
        while let Some(next) = it.peek() {
            if matches!(next.tok, Tok::Ident(_)) {
                break;
            }
            let Token { tok, loc } = it.next().unwrap();
            items.push(match tok {
                Tok::Str(s) => Item::Str(s, loc),
                Tok::Num(v) => Item::Num(v, loc),
                Tok::Bool(b) => Item::Bool(b, loc),
                Tok::Close => bail!("{loc}: ']' without '['"),
                Tok::Open => {
                    let mut list = Vec::new();
                    loop {
                        match it.next() {
                            None => bail!("{loc}: '[' without ']'"),
                            Some(Token {
                                tok: Tok::Close, ..
                            }) => break,
                            Some(Token {
                                tok: Tok::Open,
                                loc: l,
                            }) => bail!("{l}: nested '['"),
                            Some(Token {
                                tok: Tok::Ident(w),
                                loc: l,
                            }) => {
                                bail!("{l}: unexpected '{w}' inside brackets (missing ']'?)")
                            }
                            Some(Token { tok, .. }) => list.push(tok),
                        }
                    }
                    Item::List(list, loc)
                }
                Tok::Ident(_) => unreachable!(),
            });
        }
        let mut items = items.into_iter().peekable();
        let mut strings = Vec::new();
        let mut k = 0;
        while npos.is_none_or(|n| k < n) {
            match items.peek() {
                Some(Item::Str(..)) => {
                    if let Some(Item::Str(s, _)) = items.next() {
                        strings.push(s);
                    }
                }
                _ if npos.is_none() => break,
                Some(i) => bail!(
                    "{}: {name} expects {} string argument(s)",
                    i.loc(),
                    npos.unwrap()
                ),
                None => bail!(
                    "{}: {name} expects {} string argument(s)",
                    t.loc,
                    npos.unwrap()
                ),
            }
            k += 1;
        }
        let mut numbers = Vec::new();
        while let Some(Item::Num(..) | Item::List(..)) = items.peek() {
            let item = items.next().unwrap();
            let loc = item.loc().clone();
            for tok in item.toks() {
                match tok {
                    Tok::Num(v) => numbers.push(v),
                    other => bail!("{loc}: {name} expects numbers, found {}", describe(&other)),
                }
            }
        }
        let mut params = Vec::new();
        while let Some(item) = items.next() {
            let Item::Str(decl, loc) = item else {
                bail!(
                    "{}: expected a parameter declaration \"type name\"",
                    item.loc()
                );
            };
            let words: Vec<&str> = decl.split_whitespace().collect();
            if words.len() != 2 {
                bail!("{loc}: bad parameter declaration \"{decl}\" (expected \"type name\")");
            }
            let Some(value) = items.next() else {
                bail!("{loc}: parameter \"{decl}\" has no value");
            };
            let values = typed_values(words[0], &decl, value.toks(), &loc)?;
            params.push(Param {
                ty: words[0].to_string(),
                name: words[1].to_string(),
                values,
                loc,
                used: Cell::new(false),
            });
        }
        out.push(Directive {
            name,
            loc: t.loc,
            strings,
            numbers,
            params: Params(params),
        });
    }
    Ok(out)
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Str(s) => format!("string \"{s}\""),
        Tok::Num(v) => format!("number {v}"),
        Tok::Bool(b) => format!("{b}"),
        Tok::Open => "'['".into(),
        Tok::Close => "']'".into(),
    }
}

/// Checks the values of a parameter against its declared type.
fn typed_values(ty: &str, decl: &str, toks: Vec<Tok>, loc: &Loc) -> Result<Values> {
    let numeric = |toks: Vec<Tok>, integer: bool| -> Result<Values> {
        let mut v = Vec::with_capacity(toks.len());
        for t in toks {
            match t {
                Tok::Num(x) if !integer || x.fract() == 0.0 => v.push(x),
                other => bail!(
                    "{loc}: \"{decl}\" expects {}, found {}",
                    if integer { "integers" } else { "numbers" },
                    describe(&other)
                ),
            }
        }
        Ok(Values::Num(v))
    };
    let strings = |toks: Vec<Tok>| -> Result<Values> {
        let mut v = Vec::new();
        for t in toks {
            match t {
                Tok::Str(s) => v.push(s),
                other => bail!(
                    "{loc}: \"{decl}\" expects strings, found {}",
                    describe(&other)
                ),
            }
        }
        Ok(Values::Str(v))
    };
    let arity = |n: usize, v: &Values| -> Result<()> {
        if let Values::Num(x) = v {
            if x.len() % n != 0 || x.is_empty() {
                bail!(
                    "{loc}: \"{decl}\" needs a multiple of {n} numbers, got {}",
                    x.len()
                );
            }
        }
        Ok(())
    };
    let v = match ty {
        "integer" => numeric(toks, true)?,
        "float" => numeric(toks, false)?,
        "point2" | "vector2" => {
            let v = numeric(toks, false)?;
            arity(2, &v)?;
            v
        }
        "point3" | "vector3" | "normal3" | "normal" | "point" | "vector" | "rgb" | "color" => {
            let v = numeric(toks, false)?;
            arity(3, &v)?;
            v
        }
        "blackbody" => numeric(toks, false)?,
        "string" | "texture" => strings(toks)?,
        "spectrum" => {
            if toks.iter().all(|t| matches!(t, Tok::Num(_))) {
                numeric(toks, false)?
            } else {
                strings(toks)?
            }
        }
        "bool" => {
            let mut v = Vec::new();
            for t in toks {
                match t {
                    Tok::Bool(b) => v.push(b),
                    Tok::Str(s) if s == "true" || s == "false" => v.push(s == "true"),
                    other => bail!(
                        "{loc}: \"{decl}\" expects true or false, found {}",
                        describe(&other)
                    ),
                }
            }
            Values::Bool(v)
        }
        _ => bail!("{loc}: unknown parameter type '{ty}' in \"{decl}\""),
    };
    Ok(v)
}

impl Params {
    fn find(&self, name: &str) -> Option<&Param> {
        let p = self.0.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    /// A parameter by name, marked as used (for readers of their own
    /// value forms, such as `materials`' spectra).
    pub fn get(&self, name: &str) -> Option<&Param> {
        self.find(name)
    }

    /// Parameters never looked up.
    pub fn unused(&self) -> impl Iterator<Item = &Param> {
        self.0.iter().filter(|p| !p.used.get())
    }

    /// The declared type of a parameter, if present.
    pub fn ty(&self, name: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.ty.as_str())
    }

    pub fn mark_all_used(&self) {
        self.0.iter().for_each(|p| p.used.set(true));
    }

    pub fn has(&self, name: &str) -> bool {
        self.0.iter().any(|p| p.name == name)
    }

    fn nums(&self, name: &str, types: &[&str]) -> Result<Option<(&[f64], &Param)>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.ty == "texture" {
            bail!(
                "{}: \"{}\": textures are not supported (they would change the image)",
                p.loc,
                p.decl()
            );
        }
        match &p.values {
            Values::Num(v) if types.contains(&p.ty.as_str()) => Ok(Some((v, p))),
            _ => bail!(
                "{}: \"{}\": expected type {}",
                p.loc,
                p.decl(),
                types.join(" or ")
            ),
        }
    }

    /// A single float (`float` or `integer`).
    pub fn float(&self, name: &str) -> Result<Option<f64>> {
        match self.nums(name, &["float", "integer"])? {
            None => Ok(None),
            Some((v, _)) if v.len() == 1 => Ok(Some(v[0])),
            Some((_, p)) => bail!("{}: \"{}\" needs exactly one value", p.loc, p.decl()),
        }
    }

    /// A single integer.
    pub fn int(&self, name: &str) -> Result<Option<i64>> {
        match self.nums(name, &["integer"])? {
            None => Ok(None),
            Some((v, _)) if v.len() == 1 => Ok(Some(v[0] as i64)),
            Some((_, p)) => bail!("{}: \"{}\" needs exactly one value", p.loc, p.decl()),
        }
    }

    /// All values of a numeric parameter of one of `types`.
    pub fn floats(&self, name: &str, types: &[&str]) -> Result<Option<&[f64]>> {
        Ok(self.nums(name, types)?.map(|(v, _)| v))
    }

    /// Triples of a point/normal parameter as vectors.
    pub fn vec3s(&self, name: &str, types: &[&str]) -> Result<Option<Vec<Vec3>>> {
        Ok(self.floats(name, types)?.map(|v| {
            v.chunks_exact(3)
                .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
                .collect()
        }))
    }

    /// An RGB colour (`rgb`, `color`); spectra and blackbodies are errors.
    pub fn rgb(&self, name: &str) -> Result<Option<Vec3>> {
        if let Some(p) = self.0.iter().find(|p| p.name == name) {
            if p.ty == "spectrum" || p.ty == "blackbody" {
                p.used.set(true);
                bail!(
                    "{}: \"{}\": only RGB values are supported (give \"rgb {}\")",
                    p.loc,
                    p.decl(),
                    p.name
                );
            }
        }
        match self.nums(name, &["rgb", "color"])? {
            None => Ok(None),
            Some((v, _)) if v.len() == 3 => {
                Ok(Some(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)))
            }
            Some((_, p)) => bail!("{}: \"{}\" needs exactly three values", p.loc, p.decl()),
        }
    }

    pub fn bool(&self, name: &str) -> Result<Option<bool>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Bool(v) if v.len() == 1 => Ok(Some(v[0])),
            _ => bail!("{}: \"{}\": expected one bool", p.loc, p.decl()),
        }
    }

    pub fn string(&self, name: &str) -> Result<Option<&str>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Str(v) if v.len() == 1 && p.ty == "string" => Ok(Some(&v[0])),
            _ => bail!("{}: \"{}\": expected one string", p.loc, p.decl()),
        }
    }

    /// The texture name of a `texture`-typed parameter, if present.
    pub fn texture(&self, name: &str) -> Result<Option<&str>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Str(v) if v.len() == 1 && p.ty == "texture" => Ok(Some(&v[0])),
            _ => bail!("{}: \"{}\": expected one texture name", p.loc, p.decl()),
        }
    }

    /// The location of a parameter (for messages), if present.
    pub fn loc(&self, name: &str) -> Option<&Loc> {
        self.0.iter().find(|p| p.name == name).map(|p| &p.loc)
    }
}
