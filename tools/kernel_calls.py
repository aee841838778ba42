"""Lists the calls the SIMD kernels of a sphere binary make, and fails on any into the crate's own code.

    python tools/kernel_calls.py [target/release/sphere]

Each packet kernel is one function compiled with `#[target_feature]` (the trampolines of
src/simd/isa.rs) into which the generic SDF, camera and shading code is inlined. A closure or
function that LLVM leaves out of line is compiled without the kernel's vector instructions and
takes its lanes through memory: the rotation of `Instance::distance`, a closure, ran that way in
every f32 kernel, and inlining it made bench96 1.28x faster in f32 (docs/benchmarks.md). So a call
from a kernel into `sphere::` code is an error here. Calls into the standard library (a `Vec`
growing, a sort, unwinding, the thread-local set-up) are listed, not refused.

Needs `objdump` (Debian binutils).
"""

import re
import subprocess
import sys
from collections import Counter

# The kernels: the `#[target_feature]` trampolines of src/simd/isa.rs, by name (portable code
# runs in ordinary functions and is not checked).
KERNEL = re.compile(r"^sphere::simd::isa::(with_avx512|with_avx2|avx512_|avx2_)")
# Calls into the crate's own code: a function of `sphere::` or a method of one of its types.
OWN = re.compile(r"^<?sphere::")
# Once per thread, on the way in: the thread-local candidate lists.
ALLOWED = ("<sphere::engine::simd::candidates::Candidates as core::default::Default>::default",)


def calls(binary: str) -> Counter:
    """(kernel, callee) -> number of call sites, from the disassembly of `binary`."""
    out = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", "-C", binary], check=True, capture_output=True, text=True
    ).stdout
    found: Counter = Counter()
    function = None
    for line in out.splitlines():
        head = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
        if head:
            function = head.group(1)
            continue
        if function and KERNEL.match(function):
            call = re.search(r"\bcall\s+[0-9a-f]+ <(.*)>", line)
            if call:
                callee = re.sub(r"\+0x[0-9a-f]+$", "", call.group(1))
                found[(function, callee)] += 1
    return found


def main() -> int:
    binary = sys.argv[1] if len(sys.argv) > 1 else "target/release/sphere"
    found = calls(binary)
    kernels = {k for k, _ in found}
    if not kernels:
        print(f"no kernels found in {binary}: was it built from this crate, with symbols?", file=sys.stderr)
        return 1
    bad = []
    for (kernel, callee), n in sorted(found.items()):
        own = OWN.match(callee) is not None and callee not in ALLOWED
        print(f"{'REFUSED ' if own else ''}{n:3} x {kernel} -> {callee}")
        if own:
            bad.append(callee)
    if bad:
        print(
            f"{len(bad)} call(s) from a SIMD kernel into the crate's own code: mark the function, or the closure"
            " where it is passed, #[inline(always)] (see src/simd/isa.rs)",
            file=sys.stderr,
        )
        return 1
    print(f"{len(kernels)} kernels, no call into the crate's own code")
    return 0


if __name__ == "__main__":
    sys.exit(main())
