# Sourced by the GPU scripts (under .device/run.sh, which puts Warp on PYTHONPATH): where the call carries kernels
# compiled ahead (bench/cuda_cache.py into .cache-cuda, .cache-mjw), Warp's cache becomes a copy of them, so the call
# measures instead of compiling. Warp's cache root is WARP_CACHE_PATH/<its version>: modules directly under
# WARP_CACHE_PATH are ignored (measured on an H200). Once per call: a script sourced by another finds it set up.
if [ -z "${WARP_CACHE_PATH:-}" ] && { [ -d .cache-cuda ] || [ -d .cache-mjw ]; }; then
  if version=$(python3 -c "import warp; print(warp.config.version)" 2>/dev/null); then
    rm -rf /tmp/wc && mkdir -p "/tmp/wc/$version"
    for cache in .cache-cuda .cache-mjw; do [ -d "$cache" ] && cp -r "$cache"/. "/tmp/wc/$version/"; done
    export WARP_CACHE_PATH=/tmp/wc PYTHONPATH="$PWD/bench/cached_cubin${PYTHONPATH:+:$PYTHONPATH}"
    echo "kernel cache: $(ls "/tmp/wc/$version" | wc -l) modules compiled ahead for Warp $version"
  else
    echo "kernel cache: not used (no Warp on PYTHONPATH: run under bash .device/run.sh)" >&2
  fi
fi
