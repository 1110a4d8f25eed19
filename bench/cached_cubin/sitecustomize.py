"""Put on PYTHONPATH by the GPU scripts when WARP_CACHE_PATH names a cache of bench/cuda_cache.py: Warp then loads
the CUBIN kernels compiled there ahead of the call (by default it may look for PTX instead, and compile)."""

import os

if os.environ.get("WARP_CACHE_PATH"):
    try:
        import warp

        warp.config.cuda_output = "cubin"
    except ImportError:  # a Python without Warp (pip installing the wheels)
        pass
