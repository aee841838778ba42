"""Loading Mitsuba 3 with the LLVM back end of Dr.Jit on a CPU-only machine.

Dr.Jit finds libLLVM by itself only under some names. With Debian's LLVM 15 any float `dr.maximum`/`dr.minimum`
(and Mitsuba's own `mi.render`) aborts the process with `LLVM ERROR: Cannot select: fmaximum`, so a newer
libLLVM is chosen explicitly: Debian's `libllvm19` (tools/test installs it). DRJIT_LIBLLVM_PATH, when set, wins.
"""

import glob
import os

VARIANT = "llvm_ad_rgb"
LLVM_CANDIDATES = [
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
    "/usr/lib/llvm-19/lib/libLLVM.so.19.1",
    "/usr/lib/*-linux-gnu/libLLVM-19.so*",
    "/usr/lib/*-linux-gnu/libLLVM.so.19*",
]


def find_libllvm() -> str | None:
    for pattern in LLVM_CANDIDATES:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def load():
    """(mi, dr) with the llvm_ad_rgb variant set."""
    if not os.environ.get("DRJIT_LIBLLVM_PATH"):
        lib = find_libllvm()
        if lib is None:
            raise RuntimeError("libLLVM 19 not found: install Debian's libllvm19 or set DRJIT_LIBLLVM_PATH")
        os.environ["DRJIT_LIBLLVM_PATH"] = lib
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(VARIANT)
    return mi, dr
