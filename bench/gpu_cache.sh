# Sourced by the GPU scripts: where the call carries kernels compiled ahead (bench/cuda_cache.py into .cache-cuda,
# .cache-mjw), Warp's cache becomes a copy of them, so the call measures instead of compiling. Warp's cache root is
# WARP_CACHE_PATH/<its version>: modules directly under WARP_CACHE_PATH are ignored (measured on an H200).
if [ -d .cache-cuda ] || [ -d .cache-mjw ]; then
  version=$(python3 -c "import warp; print(warp.config.version)")
  rm -rf /tmp/wc && mkdir -p "/tmp/wc/$version"
  for cache in .cache-cuda .cache-mjw; do [ -d "$cache" ] && cp -r "$cache"/. "/tmp/wc/$version/"; done
  export WARP_CACHE_PATH=/tmp/wc PYTHONPATH="$PWD/bench/cached_cubin${PYTHONPATH:+:$PYTHONPATH}"
  echo "kernel cache: $(ls "/tmp/wc/$version" | wc -l) modules compiled ahead for Warp $version"
fi
