"""What `train.py` runs besides training, and its command line (arguments.py: the parser and the checks that
run before torch or warp load): `validate` (against MuJoCo), `stress`, `play` and `eval`
scenarios, the physics benchmark, `plot`, `ship`, `export-policy` (ONNX), and `blender` / `render`
(dcc.py, which runs blender_scene.py inside Blender's own python). The top of the pipeline: may
import any part of the package."""
