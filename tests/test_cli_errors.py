"""Every bad input to train.py is one line `train.py CMD: error: ...` on stderr, exit 2 (argparse) or
1 (the rest), no traceback and no file written; checked before torch or warp load, so each case
costs about a second."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import train as cli  # noqa: E402  (train.py at the root is the command line, not a package)
from warp_regail.tools import arguments as cli_arguments  # noqa: E402  (its parser and checks)

NO_GPU = cli_arguments.cuda_device_count() == 0
GOALS = {"speed.json": '[{"t": 0, "speed": "fast"}]', "negative.json": '[{"t": -1, "speed": 1.0}]',
         "hand.json": '[{"t": 0, "hand": [1, 2]}]', "notjson.json": '[{"t": 0,', "empty.json": "[]",
         "bool.json": '[{"t": 0, "speed": true}]', "throw.json": '[{"t": 0, "throw": {"mass": -1}}]',
         "ok.json": '[{"t": 0, "speed": 1.0}]'}

# (arguments, exit status, text the one-line error must hold); FILE is an existing file, RUN a
# directory with an (empty) config.yaml and checkpoint.pt and a one-row metrics.jsonl, EMPTY an empty directory
CASES = [
    ("train --envs 0", 2, "argument --envs: must be at least 1, got 0"),
    ("train --envs -5", 2, "argument --envs: must be at least 1, got -5"),
    ("train --envs two", 2, "--envs: must be a whole number, got 'two'"),
    ("train --max-samples 0", 2, "argument --max-samples: must be at least 1, got 0"),
    ("train --max-samples -5", 2, "argument --max-samples: must be at least 1"),
    ("train --seconds 5", 2, "unrecognized arguments: --seconds"),
    ("train --device tpu", 2, "argument --device: invalid choice: 'tpu'"),
    ("train --run-dir FILE", 1, "--run-dir FILE: it is a file, not a directory"),
    ("train --run-dir FILE/sub", 1, "FILE is a file, not a directory"),
    ("train --config EMPTY/missing.yaml", 1, "--config EMPTY/missing.yaml: no such file"),
    ("train --character robot", 1, "no config for character 'robot'"),
    ("train --resume EMPTY", 1, "--resume EMPTY: not a training run directory (checkpoint.pt is missing)"),
    ("train --resume RUN --envs 4", 1, "--envs cannot be changed"),
    ("train ppo.learning_rate", 1, "config override 'ppo.learning_rate' is not key=value"),
    ("train env.num_envs=0", 1, "config env.num_envs must be at least 1, got 0"),
    ("train env.physics_hz=20", 1, "env.physics_hz=20.0 is below env.control_hz=30.0: a control step needs at least one physics substep"),
    ("train env.pgs=warp", 1, "env.pgs='warp' is not one of 'auto', 'thread', 'block'"),
    ("train env.threads=2 env.fused=false", 1, "env.threads=2 needs to be 0 (all cores) or 1, or more with env.fused=true"),
    ("train env.threads=-1", 1, "env.threads=-1 needs to be 0 (all cores) or 1, or more with env.fused=true"),
    ("train env.lanes=-1", 1, "env.lanes=-1 needs to be 0 (the pipeline's graph on CUDA) or 1 to 1024"),
    ("train train.max_samples=-5", 1, "config train.max_samples must be at least 1, got -5"),
    ("eval --run-dir RUN --envs 0", 2, "argument --envs: must be at least 1, got 0"),
    ("eval --run-dir RUN --seconds -1", 2, "argument --seconds: must be positive, got -1"),
    ("eval --run-dir RUN --seconds nan", 2, "argument --seconds: must be positive, got nan"),
    ("eval --run-dir EMPTY", 1, "--run-dir EMPTY: neither a training run nor a shipped policy"),
    ("eval --run-dir RUN --speed -1", 2, "argument --speed: must be at least 0, got -1"),
    ("eval --run-dir RUN --speed fast", 2, "argument --speed: must be a number, got 'fast'"),
    ("eval --run-dir RUN --speed 1 --direction-deg inf", 2, "argument --direction-deg: must be a finite number, got inf"),
    ("eval --run-dir RUN --direction-deg 30", 1, "--direction-deg needs --speed"),
    ("eval --run-dir RUN --device tpu", 1, "--device tpu: not a device (cpu, cuda or cuda:N)"),
    ("eval --run-dir RUN --envs 2 --threads 4", 1, "--threads 4: more than the 2 envs"),
    ("plot --run-dir EMPTY --out c.png", 1, "EMPTY: no metrics.jsonl there"),
    ("plot --run-dir RUN --out FILE/c.png", 1, "--out FILE/c.png: cannot write there (Not a directory)"),
    ("plot --run-dir RUN --out EMPTY", 1, "--out EMPTY: is a directory"),
    ("plot --run-dir RUN --out c.xyz", 1, "c.xyz: must end in an image format matplotlib writes (.avif, .eps"),
    ("plot --run-dir RUN --out curves", 1, "curves: must end in an image format matplotlib writes"),
    ("ship --run-dir EMPTY --out shipped", 1, "--run-dir EMPTY: not a training run directory (checkpoint.pt is missing)"),
    ("ship --run-dir RUN --out RUN", 1, "--out RUN: exists and holds other files than a shipped policy's"),
    ("ship --run-dir RUN --out FILE", 1, "--out FILE: it is a file, not a directory"),
    ("play --run-dir RUN --goals EMPTY/ok.json --out x.usd --seconds 0", 2, "argument --seconds: must be positive, got 0"),
    ("play --run-dir RUN --goals EMPTY/speed.json --out x.usd", 1, "goal 0: 'speed' must be a number >= 0, got 'fast'"),
    ("play --run-dir RUN --goals EMPTY/bool.json --out x.usd", 1, "goal 0: 'speed' must be a number >= 0, got True"),
    ("play --run-dir RUN --goals EMPTY/negative.json --out x.usd", 1, "goal 0: 't' must be a number >= 0, got -1"),
    ("play --run-dir RUN --goals EMPTY/hand.json --out x.usd", 1, "goal 0: 'hand' is a position [x, y, z]"),
    ("play --run-dir RUN --goals EMPTY/throw.json --out x.usd", 1, "throw mass must be a positive number, got -1"),
    ("play --run-dir RUN --goals EMPTY/notjson.json --out x.usd", 1, "notjson.json: not a valid goal script"),
    ("play --run-dir RUN --goals EMPTY/empty.json --out x.usd", 1, "a goal script is a non-empty list"),
    ("play --run-dir RUN --goals EMPTY/missing.json --out x.usd", 1, "missing.json"),
    ("play --run-dir RUN --goals EMPTY/ok.json --out FILE/x.usd", 1, "--out FILE/x.usd: cannot write there (Not a directory)"),
    ("play --run-dir EMPTY --goals EMPTY/ok.json --out x.usd", 1, "--run-dir EMPTY: neither a training run nor a shipped policy"),
    ("play --run-dir RUN --goals EMPTY/ok.json --out x.usd --bvh x.txt", 1, "--bvh x.txt: must end in .bvh"),
    ("play --run-dir RUN --goals EMPTY/ok.json --out x.usd --bvh FILE/x.bvh", 1, "--bvh FILE/x.bvh: cannot write there"),
    ("export-policy --run-dir RUN --out x.pt", 1, "--out x.pt: must end in .onnx"),
    ("export-policy --run-dir RUN --out EMPTY/no/x.onnx", 1, "cannot write there (No such file or directory)"),
    ("export-policy --run-dir EMPTY --out x.onnx", 1, "--run-dir EMPTY: neither a training run nor a shipped policy"),
    ("blender EMPTY/missing.usd --out FILE/x.blend", 1, "--out FILE/x.blend: cannot write there (Not a directory)"),
    ("render EMPTY/missing.usd --out x.gif --every 0", 2, "argument --every: must be at least 1, got 0"),
    ("render EMPTY/missing.usd --out x.png --size 8 8", 2, "argument --size: must be at least 16, got 8"),
    ("render EMPTY/missing.usd --out x.gif --samples 0", 2, "argument --samples: must be at least 1, got 0"),
    ("render EMPTY/missing.usd --out EMPTY/no/x.gif", 1, "--out EMPTY/no/x.gif: cannot write there"),
    ("export --character humanoid --out x.txt", 1, "--out x.txt: must end in .usd, .usdc, .usda"),
    ("export --character humanoid --out EMPTY.usd", 1, "is a directory"),
    ("export --character humanoid --out EMPTY/no/x.usd", 1, "--out EMPTY/no/x.usd: cannot write there (No such file or directory)"),
    ("export --character humanoid --out FILE/x.usda", 1, "--out FILE/x.usda: cannot write there (Not a directory)"),
    ("export --character robot --out x.usd", 1, "unknown character 'robot'"),
    ("clip --character humanoid --clip EMPTY/missing.json", 1, "missing.json"),
    ("clip --character humanoid --units 0", 2, "argument --units: must be positive, got 0"),
    ("clip --character humanoid --stance-height -0.1", 2, "argument --stance-height: must be positive, got -0.1"),
    ("train --clip EMPTY/missing.bvh", 1, "--clip EMPTY/missing.bvh: no such file"),
    ("train --character EMPTY/mine.xml", 1, "--character EMPTY/mine.xml: no such file"),
    ("convert --character EMPTY/missing.xml --out x.xml", 1, "--character EMPTY/missing.xml: no such file"),
    ("convert --character FILE --out FILE/x.xml", 1, "--out FILE/x.xml: cannot write there (Not a directory)"),
    ("convert --character FILE --out x.xml --kp-max -1", 2, "argument --kp-max: must be positive, got -1"),
    ("convert --character FILE --out x.xml --device tpu", 1, "--device tpu: not a device (cpu, cuda or cuda:N)"),
    ("clip --character humanoid --format mp4", 2, "argument --format: invalid choice: 'mp4'"),
    ("validate --character humanoid --states 0", 2, "argument --states: must be at least 1, got 0"),
    ("validate --character humanoid --device gpu", 1, "--device gpu: not a device (cpu, cuda or cuda:N)"),
    ("stress --character humanoid --envs 0", 2, "argument --envs: must be at least 1, got 0"),
    ("stress --character humanoid --steps -1", 2, "argument --steps: must be at least 1, got -1"),
    ("stress --character humanoid --pgs-iterations 0", 2, "argument --pgs-iterations: must be at least 1, got 0"),
    ("stress --character humanoid --physics-hz 0", 2, "argument --physics-hz: must be positive, got 0"),
    ("stress --character humanoid --device cuda:7", 1, "--device cuda:7: no such CUDA device on this machine"),
    ("bench physics --envs 4 0", 2, "argument --envs: must be at least 1, got 0"),
    ("bench physics --seconds 0", 2, "argument --seconds: must be positive, got 0"),
    ("bench physics --block-dim 2048", 2, "argument --block-dim: must be at most 1024, got 2048"),
    ("bench physics --block-dim 0", 2, "argument --block-dim: must be at least 1, got 0"),
    ("bench physics --pgs warp", 2, "argument --pgs: invalid choice: 'warp'"),
    ("bench physics --threads 2", 1, "--threads 2: needs --fused"),
    ("bench physics --fused --threads 4 --envs 2 8", 1, "--threads 4: more than the 2 envs of a run"),
    ("bench physics --fused --threads 0", 2, "argument --threads: must be at least 1, got 0"),
    ("bench physics --lanes 32", 1, "--lanes 32: needs --fused"),
    ("bench physics --max-registers 128", 1, "--max-registers 128: needs --fused"),
    ("bench physics --fused --lanes 2048", 2, "argument --lanes: must be at most 1024, got 2048"),
    ("bench walking", 2, "argument what: invalid choice: 'walking'"),
]
if NO_GPU:
    CASES += [("train --device cuda", 1, "--device cuda: no such CUDA device on this machine (0 found); use --device cpu")]


@pytest.fixture
def places(tmp_path):
    (tmp_path / "FILE").write_text("not a directory\n")
    (tmp_path / "EMPTY").mkdir()
    (tmp_path / "EMPTY.usd").mkdir()
    for name, text in GOALS.items():
        (tmp_path / "EMPTY" / name).write_text(text)
    (tmp_path / "RUN").mkdir()
    for name in ("config.yaml", "checkpoint.pt"):
        (tmp_path / "RUN" / name).write_text("")
    (tmp_path / "RUN" / "metrics.jsonl").write_text('{"iteration": 1, "samples": 64, "r_v": 0.1}\n')
    return tmp_path


def tree(path) -> dict:
    return {str(p.relative_to(path)): p.stat().st_size for p in path.rglob("*")}


@pytest.mark.parametrize("arguments, status, message", CASES, ids=[case[0] for case in CASES])
def test_bad_input_is_one_line_and_writes_nothing(places, arguments, status, message):
    command = arguments.split()[0]
    before = tree(places)
    result = subprocess.run([sys.executable, os.path.join(ROOT, "train.py"), *arguments.split()], capture_output=True, text=True,
                            cwd=places)
    lines = [line for line in result.stderr.splitlines() if not line.startswith("Warp CUDA warning")]  # warp's, on GPU-less hosts
    assert result.returncode == status, result.stderr
    # one error line, last; before it at most our own start-up lines (a config value is checked after torch loads)
    assert "Traceback" not in result.stderr and all(line.startswith(f"train.py {command}: ") for line in lines), result.stderr
    assert [line for line in lines if ": error: " in line] == lines[-1:], result.stderr
    assert lines[-1].startswith(f"train.py {command}: error: ") and message in lines[-1], lines[-1]
    assert tree(places) == before  # no run dir, no output file, no probe left behind


@pytest.mark.parametrize("arguments, status, message", CASES, ids=[case[0] for case in CASES])
def test_with_json_the_error_is_also_the_last_stdout_line(places, monkeypatch, capsys, arguments, status, message):
    monkeypatch.chdir(places)  # in-process main(): the same code path as above, without a second interpreter per case
    assert cli.main(arguments.split() + ["--json"]) == status
    captured = capsys.readouterr()
    error = captured.err.strip().splitlines()[-1].split(": error: ", 1)[1]
    assert message in error and json.loads(captured.out.strip().splitlines()[-1]) == {"error": error, "problems": [error]}


def test_the_command_line_names_the_package_constants_it_checks_against():
    from warp_regail.io.usd import EXTENSIONS
    from warp_regail.runner import CHECKPOINT, POLICY
    from warp_regail.sim.simulator import PGS_VARIANTS
    from warp_regail.tools.ship import FILES

    assert set(cli_arguments.USD_EXTENSIONS) == set(EXTENSIONS) and (cli_arguments.CHECKPOINT, cli_arguments.POLICY) == (CHECKPOINT, POLICY)
    assert set(cli_arguments.SHIPPED_FILES) == set(FILES)
    assert cli_arguments.PGS_VARIANTS == PGS_VARIANTS


def test_parsing_and_checking_import_neither_torch_nor_warp(tmp_path):
    """train.py, its parser and a command's checks stay light: the errors above come before torch or warp load."""
    goals = tmp_path / "goals.json"
    goals.write_text(GOALS["ok.json"])
    (tmp_path / "config.yaml").write_text("")
    (tmp_path / "checkpoint.pt").write_text("")
    code = (f"import sys; sys.path.insert(0, {ROOT!r}); import train; "
            f"args = train.build_parser().parse_args(['play', '--run-dir', {str(tmp_path)!r}, '--goals', {str(goals)!r}, "
            f"'--out', {str(tmp_path / 'x.usd')!r}]); args.check(args); "
            "print(sorted(name for name in ('torch', 'warp') if name in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0 and result.stdout.strip() == "[]", result.stderr


def test_a_corrupt_checkpoint_is_named_without_torch_advice(tmp_path):
    from warp_regail.errors import InputError
    from warp_regail.learn.checkpoint import load_checkpoint

    path = tmp_path / "checkpoint.pt"
    for content in (os.urandom(4096), b"PK\x03\x04" + os.urandom(200)):
        path.write_bytes(content)
        with pytest.raises(InputError) as error:
            load_checkpoint(str(path), {})
        assert str(error.value).startswith(f"{path}: not a readable checkpoint") and "weights_only" not in str(error.value)
        assert "\n" not in str(error.value)


def test_a_clip_past_its_limits_fails_and_export_warns(tmp_path):
    clip = json.load(open(os.path.join(ROOT, "characters", "humanoid_walk.json")))
    clip["joints"]["abdomen"] = [[angle + 20.0 for angle in row] for row in clip["joints"]["abdomen"]]
    path = tmp_path / "bent.json"
    path.write_text(json.dumps(clip))
    train = [sys.executable, os.path.join(ROOT, "train.py")]
    result = subprocess.run(train + ["clip", "--character", "humanoid", "--clip", str(path)], capture_output=True, text=True)
    assert result.returncode == 1
    assert "limits: FAILS: angles outside the joint limits (worst 11" in result.stdout and "within limits" not in result.stdout
    out = tmp_path / "bent.usda"
    result = subprocess.run(train + ["export", "--character", "humanoid", "--clip", str(path), "--out", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 0 and out.exists()
    assert f"train.py export: warning: {path} fails validation: limits: angles outside the joint limits" in result.stderr
