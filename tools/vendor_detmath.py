"""Regenerate the engine's deterministic math (phs_blocks/engine/detmath_*.c) from musl's sources.

Usage: python tools/vendor_detmath.py MUSL_CHECKOUT [COMMIT]

MUSL_CHECKOUT is a clone of musl (git://git.musl-libc.org/musl, or its GitHub mirror bminor/musl); the
files are taken from its src/math/ unchanged in their arithmetic: names made private, the fused
multiply-add paths disabled, two compiler warnings silenced without changing a result.
"""

import re
import subprocess
import sys
from pathlib import Path

CHECKOUT = Path(sys.argv[1]) if len(sys.argv) > 1 else None
if CHECKOUT is None or not (CHECKOUT / "src" / "math").is_dir():
    sys.exit("usage: python tools/vendor_detmath.py MUSL_CHECKOUT [COMMIT]  (a clone of musl with src/math/)")
M = CHECKOUT / "src" / "math"
OUT = Path(__file__).resolve().parents[1] / "phs_blocks" / "engine"
COMMIT = sys.argv[2] if len(sys.argv) > 2 else subprocess.run(
    ["git", "-C", str(CHECKOUT), "rev-parse", "--short=8", "HEAD"], capture_output=True, text=True).stdout.strip()

def body(name):
    s = (M / name).read_text()
    s = re.sub(r'#include\s+["<](libm\.h|features\.h|exp_data\.h|pow_data\.h|log_data\.h|math\.h|stdint\.h)[">]\n', "", s)
    s = s.replace("extern hidden const struct", "static const struct")
    s = s.replace("hidden ", "static ")
    s = s.replace("__FP_FAST_FMA", "DETMATH_FMA")
    # data definitions: "const struct exp_data __exp_data = {" -> static
    s = re.sub(r"^const struct (\w+) (\w+) = \{", r"static const struct \1 \2 = {", s, flags=re.M)
    # data headers declare the object before the definition; drop that declaration's name so the struct stays
    s = re.sub(r"^static const struct (\w+) \{(.*?)\} (\w+);", r"struct \1 {\2};", s, flags=re.M | re.S)
    s = re.sub(r"^#ifndef _\w+_H\n#define _\w+_H\n", "", s, flags=re.M)
    s = re.sub(r"^#endif\s*\Z", "", s.rstrip() + "\n", flags=re.M)
    for old, new in (("__rem_pio2_large", "detmath_rem_pio2_large"), ("__rem_pio2", "detmath_rem_pio2"),
                     ("__sin", "detmath_sin_kernel"), ("__cos", "detmath_cos_kernel"),
                     ("__math_oflow", "detmath_oflow"), ("__math_uflow", "detmath_uflow"),
                     ("__math_xflow", "detmath_xflow"), ("__math_invalid", "detmath_invalid"),
                     ("__math_divzero", "detmath_divzero"), ("__exp_data", "detmath_exp_data"),
                     ("__pow_log_data", "detmath_pow_log_data"), ("__log_data", "detmath_log_data")):
        s = re.sub(r"\b" + re.escape(old) + r"\b", new, s)
    # internal functions static; public ones renamed
    s = re.sub(r"^(int|double) (detmath_\w+)\(", r"static \1 \2(", s, flags=re.M)
    for f in ("sin", "cos", "atan", "atan2", "pow", "log"):
        s = re.sub(r"^double " + f + r"\(", ("static double detmath_" + f if f == "atan" else "double phs_" + f) + "(", s, flags=re.M)
        s = re.sub(r"\b(?<!phs_)(?<!detmath_)" + f + r"\((?=[^)]*\);)", ("detmath_" if f == "atan" else "phs_") + f + "(", s) if f == "atan" else s
    if name == "atan2.c":
        s = s.replace("z = atan(fabs(y/x));", "z = detmath_atan(fabs(y/x));")
    s = s.replace("if ((ix-0x3ff00000 | lx) == 0)", "if (((ix-0x3ff00000) | lx) == 0)")
    s = s.replace("double z,fw,f[20],fq[20],q[20];", "double z,fw,f[20],fq[20]={0},q[20];")
    undef = "".join(f"#undef {m}\n" for m in ("N", "T", "A", "B", "C", "Ln2hi", "Ln2lo", "OFF", "Shift", "InvLn2N",
                                               "NegLn2hiN", "NegLn2loN", "SIGN_BIAS", "C2", "C3", "C4", "C5", "C6"))
    return f"\n/* ---- musl src/math/{name} ---- */\n" + undef + s
    return f"\n/* ---- musl src/math/{name} ---- */\n" + s

HEAD = """/* Deterministic double-precision {what} for the engine, so that a run gives the same bits on every
 * platform and C library (glibc, msvcrt/UCRT under mingw-w64, macOS): the host libm's sin/cos/atan2/pow/log
 * differ in the last bit between them, and an integrator's step decisions amplify one bit to ~1e-8 of
 * the trajectory. Taken unchanged in their arithmetic from musl libc (commit {commit}, MIT licence,
 * Copyright (c) 2005-2020 Rich Felker et al.; fdlibm parts Copyright (C) 1993 Sun Microsystems;
 * pow/log/exp tables Copyright (c) 2018 Arm Limited), with names made private, fused multiply-add
 * paths disabled (DETMATH_FMA 0: compilers must not choose them per target) and no errno. */
#include "detmath.h"
#include "detmath_internal.h"
"""
def write(target, what, parts):
    text = HEAD.format(what=what, commit=COMMIT) + "".join(body(p) for p in parts)
    (OUT / target).write_text(text)

write("detmath_trig.c", "sine, cosine and arc tangent",
      ["__rem_pio2_large.c", "__rem_pio2.c", "__sin.c", "__cos.c", "sin.c", "cos.c", "atan.c", "atan2.c"])
write("detmath_pow.c", "power", ["exp_data.h", "exp_data.c", "pow_data.h", "pow_data.c", "pow.c"])
write("detmath_log.c", "natural logarithm", ["log_data.h", "log_data.c", "log.c"])
