"""Registers, stack and spills of the fused control step on sm_ARCH, measured without a GPU: the kernel of each
variant (bench/cuda_cache.py's --variant flags) is compiled to PTX by Warp's NVRTC and assembled by a ptxas
(`ptxas -v`), e.g. the one in the `nvidia-cuda-nvcc-cu12` wheel:

    python -m bench.kernel_resources --ptxas PATH/ptxas --variant=--fused "--variant=--fused --lanes 8"

What an SM can hold follows from the registers (65,536 per SM, allocated per warp in units of 256): 255 per
thread, 8 warps. A ptxas older than Warp's NVRTC rejects its PTX's .version: --ptx-version sets the one written
(8.8 for CUDA 12.9's ptxas), which is safe where the code uses nothing newer.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import tempfile

import warp as wp

from bench.cuda_cache import compile_module, recorded_modules, simulator_variant


def resources(ptxas: str, ptx: str, arch: int, version: str | None) -> dict:
    """ptxas -v's registers, stack frame and spill bytes of the (one) kernel in `ptx`."""
    if version:
        with open(ptx) as handle:
            text = re.sub(r"^\.version [0-9.]+", f".version {version}", handle.read(), count=1, flags=re.M)
        with open(ptx, "w") as handle:
            handle.write(text)
    result = subprocess.run([ptxas, "-v", f"-arch=sm_{arch}", "-O3", ptx, "-o", os.devnull], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"kernel_resources: ptxas failed on {ptx}: {result.stderr.strip()[:300]}")
    report = result.stderr
    number = lambda pattern: int(re.findall(pattern, report)[-1]) if re.findall(pattern, report) else 0
    registers = number(r"Used (\d+) registers")
    return {"registers": registers, "stack_bytes": number(r"(\d+) bytes stack frame"),
            "spill_store_bytes": number(r"(\d+) bytes spill stores"), "spill_load_bytes": number(r"(\d+) bytes spill loads"),
            "warps_per_sm": min(64, 65536 // (-(-registers * 32 // 256) * 256)) if registers else None}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ptxas", required=True)
    parser.add_argument("--arch", type=int, default=90)
    parser.add_argument("--ptx-version", default="8.8", help="the PTX .version written for this ptxas ('' keeps Warp's)")
    parser.add_argument("--variant", action="append", required=True, help='bench physics sim flags, e.g. "--fused --lanes 8"')
    args = parser.parse_args()
    wp.config.enable_cpu_blocks = True
    with tempfile.TemporaryDirectory() as out:
        for variant in args.variant:
            modules = recorded_modules(simulator_variant(shlex.split(variant)))
            for (name, block_dim, _), module in modules.items():
                if name.startswith("control_step"):
                    print(variant, resources(args.ptxas, compile_module(module, block_dim, args.arch, out, use_ptx=True)[0], args.arch,
                                                    args.ptx_version),
                          flush=True)


if __name__ == "__main__":
    main()
