"""Attributes the samples of a `perf record` of a sphere binary to the renderer's inlined call chains.

    perf record -F 4000 -o DATA target/release/sphere render SCENE --size WxH --threads 1 -o out.ppm
    python3 tools/perf_inline.py DATA target/release/sphere [--depth 2] [--match TEXT] [--top 30]

The packet kernels are single functions (src/simd/isa.rs) into which the whole march, the culling
and the SDFs are inlined, so `perf report` puts nearly every sample into `with_avx512` and, by
source line, into the lane arithmetic (src/simd/lanes.rs). This tool asks `addr2line -i` for the
chain of inlined frames of each sampled address and counts the chains of the crate's own frames
from the outside in, `--depth` of them: with 2, "the march's call of the scene's distance" and "the
march's call of the candidate selection" come apart. `--match TEXT` keeps the samples whose chain
contains TEXT and shows their innermost frames of the crate instead (what a part spends its time on).

The binary must be the one that was recorded (its symbols are read with `nm`; a rebuilt binary
gives wrong lines). It needs debug line tables: the release profile has them. Needs `perf`, `nm`
and `addr2line` (Debian linux-perf and binutils).
"""

import argparse
import os
import re
import subprocess
from collections import Counter

# The `#[target_feature]` trampolines of src/simd/isa.rs, by their short names.
KERNEL = re.compile(r"^(with_)?(avx512|avx2)")


def sampled_addresses(data: str, binary: str) -> list[int]:
    """The file addresses of the samples in `binary`, from perf's symbol+offset."""
    script = subprocess.run(
        ["perf", "script", "-i", data, "-F", "ip,sym,symoff,dso", "--no-demangle"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    symbols = {}
    for line in subprocess.run(["nm", binary], capture_output=True, text=True, check=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            symbols[parts[2]] = int(parts[0], 16)
    addresses = []
    for line in script.splitlines():
        fields = line.split()
        # ip, symbol+offset, (dso); perf shortens nothing of a path it was given.
        if len(fields) != 3 or fields[2] != f"({os.path.realpath(binary)})":
            continue
        name, _, offset = fields[1].rpartition("+0x")
        if name in symbols:
            addresses.append(symbols[name] + int(offset, 16))
    return addresses


def chains(binary: str, addresses: list[int]) -> list[list[tuple[str, str]]]:
    """Per address, its inlined frames (function, path:line within it), innermost first."""
    out = subprocess.run(
        ["addr2line", "-e", binary, "-i", "-f", "-C", "-a"] + [hex(a) for a in addresses],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    result: list[list[str]] = []
    for line in out:
        if line.startswith("0x"):
            result.append([])
        elif line and result:
            result[-1].append(line)
    return [[(c[i], c[i + 1].split(" ")[0]) for i in range(0, len(c) - 1, 2)] for c in result]


def bare(function: str) -> str:
    """A function's path without its generic arguments."""
    for _ in range(8):
        function = re.sub(r"<[^<>]*>", "", function)
    return function


def short(function: str) -> str:
    """A function's name without its path and generic arguments."""
    return bare(function).split("::")[-1]


def ours(function: str, location: str) -> bool:
    """Whether a frame is the crate's own code, other than a kernel trampoline. Inlined frames are
    named without their paths, so this goes by the source file: not the standard library's
    (/rustc/...) nor a dependency's (the cargo registry)."""
    own_file = location.startswith("/") and not location.startswith("/rustc/") and "/registry/" not in location
    return own_file and not KERNEL.match(short(function))


def frame(function: str, location: str) -> str:
    return f"{short(function)}@{location.split('/')[-1]}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("data", help="the perf.data file")
    parser.add_argument("binary", help="the sphere binary that was recorded")
    parser.add_argument("--depth", type=int, default=2, help="own frames per chain, from the outside (default 2)")
    parser.add_argument("--match", help="only samples whose chain contains this; shows their innermost frames")
    parser.add_argument("--top", type=int, default=30, help="rows to print (default 30)")
    args = parser.parse_args()

    frames = chains(args.binary, sampled_addresses(args.data, args.binary))
    if not frames:
        raise SystemExit(f"no samples of {args.binary} in {args.data}: is it the binary that was recorded?")
    counts: Counter = Counter()
    for chain in frames:
        named = [frame(f, loc) for f, loc in chain]
        # The crate's frames, innermost first; the kernel trampolines (the outermost frame of
        # nearly every sample) left out.
        own = [frame(f, loc) for f, loc in chain if ours(f, loc)]
        if args.match is not None:
            if any(args.match in n for n in named):
                counts[" < ".join(own[:4]) if own else f"(outside the crate) {named[0]}"] += 1
            continue
        own.reverse()
        counts[" > ".join(own[: args.depth]) if own else f"(outside the crate) {named[-1] if named else '?'}"] += 1
    print(f"{len(frames)} samples of {args.binary}" + (f", {sum(counts.values())} matching" if args.match else ""))
    for key, n in counts.most_common(args.top):
        print(f"{100 * n / len(frames):5.1f}%  {key}")


if __name__ == "__main__":
    main()
