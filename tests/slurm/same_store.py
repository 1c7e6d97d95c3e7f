#!/usr/bin/env python3
"""same_store.py A B: exit 0 when results stores A and B are the same
measurement: every EXR byte for byte, and every number of summary.json
equal except timings (the "time" block, the convergence points' "time_s" and
the efficiencies 1/(relMSE·T), 1/(MSE·T) derived from them) and the
reference's "source" (rendered / cached). Prints what
differs otherwise."""
import hashlib, json, os, sys

def exrs(root):
    out = {}
    for d, _, files in os.walk(root):
        for f in files:
            if f.endswith(".exr"):
                p = os.path.join(d, f)
                out[os.path.relpath(p, root)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out

# figures that are timings or derived from them, and the reference's origin
TIMED = ("time", "time_s", "runs_time_s", "pass_per_run_s", "efficiency", "efficiency_mse", "relative_efficiency", "source")

def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in TIMED}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x

a, b = sys.argv[1], sys.argv[2]
ea, eb = exrs(a), exrs(b)
bad = sorted(k for k in set(ea) | set(eb) if ea.get(k) != eb.get(k))
sa = strip(json.load(open(os.path.join(a, "summary.json"))))
sb = strip(json.load(open(os.path.join(b, "summary.json"))))
if not ea:
    print(f"no EXR in {a}"); sys.exit(1)
if bad:
    print(f"{len(bad)} of {len(ea)} EXRs differ, e.g. {bad[:5]}"); sys.exit(1)
if sa != sb:
    for k in sa:
        if sa[k] != sb.get(k):
            print(f"summary.json differs in '{k}'")
    sys.exit(1)
print(f"same store: {len(ea)} EXRs byte for byte, summary.json equal except timings")
