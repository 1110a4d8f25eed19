"""What `train.py` runs besides training: `validate` (against MuJoCo), `stress`, `play` and `eval`
scenarios, and the physics benchmark. The top of the pipeline: may import any part of the package."""
