"""`train.py blender` and `train.py render` on the bundled humanoid walk's USD (60 fps, 64 frames,
not Blender's 24): the saved .blend read back with real bpy (tests/blend_probe.py) against our FK,
and the rendered pixels against Blender's camera projection of the FK link positions."""

import json
import os
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import HERE
from test_cli import train
from test_usd import BLENDER_PYTHON, shape_prims, world_matrix
from pxr import Usd
from warp_regail import load_character
from warp_regail.assets import motion
from warp_regail.assets.kinematics import evaluate

needs_blender = pytest.mark.skipif(not os.path.exists(BLENDER_PYTHON), reason=f"no Blender python at {BLENDER_PYTHON} "
                                   "(set WARP_REGAIL_BLENDER_PYTHON; .ci/run installs bpy into .venv-blender)")
FRAMES = [0, 25, 50, 63]  # the GIF's frames are every 25th: the first three
SIZE = (96, 72)


class Walk:
    """The humanoid's bundled walk, exported to USD, with its FK poses."""

    def __init__(self, directory, skel):
        self.character = load_character("humanoid")
        self.clip = motion.load_clip(motion.bundled_clip_path(self.character), self.character)
        self.poses = evaluate(self.character, self.clip.q())
        self.rest = evaluate(self.character, self.character.rest_q())
        self.usd = str(directory / ("walk_skel.usd" if skel else "walk.usd"))
        result = train("export", "--character", "humanoid", "--out", self.usd, *(["--skel"] if skel else []))
        assert result.returncode == 0, result.stderr

    def link(self, f, link):
        return world_matrix(self.poses["link_pos"][f, link], self.poses["link_quat"][f, link])

    def bind(self, link):
        return world_matrix(self.rest["link_pos"][0, link], self.rest["link_quat"][0, link])

    def shape(self, f, shape):
        return self.link(f, shape.link) @ world_matrix(shape.pos, shape.quat, shape.size if shape.kind == "box" else (1, 1, 1))


def blender(walk, tmp_path, points=None):
    """`train.py blender` on the walk, then the probe's report of the saved .blend."""
    out = tmp_path / (os.path.basename(walk.usd)[:-4] + ".blend")
    result = train("blender", walk.usd, "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1]) == {"usd": walk.usd, "out": str(out), "fps": 60.0, "frames": [0, 63]}
    request, report = tmp_path / "request.json", tmp_path / "report.json"
    request.write_text(json.dumps({"frames": FRAMES, "size": SIZE, "points": points or {}}))
    run = subprocess.run([BLENDER_PYTHON, os.path.join(HERE, "blend_probe.py"), str(out), str(request), str(report)],
                         capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return json.loads(report.read_text())


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    return Walk(tmp_path_factory.mktemp("walk"), skel=False)


@needs_blender
def test_blend_has_the_stage_rate_range_and_our_link_poses(walk, tmp_path):
    report = blender(walk, tmp_path)
    assert report["fps"] == pytest.approx(walk.clip.fps) and report["frame_range"] == [0, walk.clip.num_frames - 1]
    objects, character = report["objects"], walk.character
    stage = Usd.Stage.Open(walk.usd)
    for f in FRAMES:
        for link_index, link in enumerate(character.links):
            blend = np.array(objects[f"/World/Characters/c0/c0_{link.name}"]["matrices"][str(f)])
            assert np.abs(blend - walk.link(f, link_index)).max() <= 1e-4, (f, link.name)
        for shape, gprim in shape_prims(stage, 0, character):
            entry = objects[str(gprim.GetPath())]
            assert entry["type"] == "MESH" and entry["materials"] == ["regail_display_color"]
            assert np.abs(np.array(entry["matrices"][str(f)]) - walk.shape(f, shape)).max() <= 1e-4, (f, shape.name)
    # the camera keeps its place beside the root in x and y, at a fixed height
    offsets = np.array([np.array(report["camera"][str(f)]) - [*walk.poses["link_pos"][f, 0, :2], 0.0] for f in FRAMES])
    assert np.abs(offsets - offsets[0]).max() <= 1e-4 and offsets[0][1] < -1.0 and offsets[0][2] > 0.5
    assert {"regail_ground", "regail_sun", "regail_camera"} <= set(report["names"])


@needs_blender
def test_skel_blend_is_an_armature_whose_bones_and_shapes_follow_our_links(tmp_path):
    walk = Walk(tmp_path, skel=True)
    report = blender(walk, tmp_path)
    character = walk.character
    assert report["fps"] == pytest.approx(walk.clip.fps) and report["frame_range"] == [0, walk.clip.num_frames - 1]
    (armature,) = report["armatures"].values()
    assert armature["action"] and sorted(armature["bones"]) == sorted(link.name for link in character.links)
    for f in FRAMES:
        for link_index, link in enumerate(character.links):
            bone = armature["bones"][link.name]
            # the bone's motion from its rest pose is the link's from its bind pose
            moved = np.array(bone["pose"][str(f)]) @ np.linalg.inv(bone["rest"])
            assert np.abs(moved - walk.link(f, link_index) @ np.linalg.inv(walk.bind(link_index))).max() <= 1e-4, (f, link.name)
            assert np.abs(np.array(bone["pose"][str(f)])[:3, 3] - walk.poses["link_pos"][f, link_index]).max() <= 1e-4
    shaped = {shape.link for shape in character.shapes}
    for link_index in shaped:
        entry = report["objects"][f"/World/Characters/c0/c0_skel/c0_{character.links[link_index].name}"]
        assert entry["parent_type"] == "BONE" and entry["parent_bone"] == character.links[link_index].name
        for f in FRAMES:
            assert np.abs(np.array(entry["matrices"][str(f)]) - walk.link(f, link_index)).max() <= 1e-4, (f, link_index)


def character_mask(image):
    """Pixels of the body's orange (0.80, 0.55, 0.35): red well above blue, which the grey ground,
    its grid and shadows and the blue-grey sky are not."""
    rgb = np.asarray(image.convert("RGB"), dtype=np.int32)
    return rgb[..., 0] - rgb[..., 2] > 40


@needs_blender
def test_rendered_character_lies_where_the_camera_projects_the_links_and_moves(walk, tmp_path):
    out = tmp_path / "walk.gif"
    result = train("render", walk.usd, "--out", str(out), "--size", *map(str, SIZE), "--every", "25", "--frames", "3",
                   "--samples", "4", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["frames"] == 3
    gif = Image.open(out)
    assert gif.n_frames == 3 and gif.size == SIZE and gif.info["duration"] == pytest.approx(1000 * 25 / 60, abs=10)
    masks = []
    for k in range(3):
        gif.seek(k)
        masks.append(character_mask(gif))
    points = {str(f): walk.poses["link_pos"][f].tolist() for f in FRAMES}
    pixels = blender(walk, tmp_path, points)["pixels"]
    for mask, f in zip(masks, FRAMES[:3]):
        seen = np.array(pixels[str(f)])
        assert (seen[:, 2] > 0).all() and (seen[:, 0] >= 0).all() and (seen[:, 0] < SIZE[0]).all()
        assert (seen[:, 1] >= 0).all() and (seen[:, 1] < SIZE[1]).all()  # every link in view
        # every link's origin (a joint, inside or at the end of its capsules) is drawn in the body's colour
        columns, rows = seen[:, 0].astype(int), seen[:, 1].astype(int)
        near = [mask[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].any() for r, c in zip(rows, columns)]
        assert np.mean(near) >= 0.9, (f, near)
        # and the body's pixels lie about the links, nowhere else
        rows_drawn, columns_drawn = np.nonzero(mask)
        margin = 0.15 * SIZE[1]  # a head or foot reaches past its link origin
        assert columns_drawn.min() >= seen[:, 0].min() - margin and columns_drawn.max() <= seen[:, 0].max() + margin, f
        assert rows_drawn.min() >= seen[:, 1].min() - margin and rows_drawn.max() <= seen[:, 1].max() + margin, f
    for first, second in zip(masks, masks[1:]):
        assert (first ^ second).sum() > 0.2 * first.sum()  # the limbs moved


@needs_blender
def test_png_and_mp4_previews(walk, tmp_path):
    png, mp4 = tmp_path / "frame.png", tmp_path / "walk.mp4"
    result = train("render", walk.usd, "--out", str(png), "--size", "64", "48", "--start", "30", "--samples", "2")
    assert result.returncode == 0, result.stderr
    image = Image.open(png)
    assert image.size == (64, 48) and character_mask(image).sum() > 20
    result = train("render", walk.usd, "--out", str(mp4), "--size", "64", "48", "--every", "30", "--samples", "2", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["frames"] == 3
    head = mp4.read_bytes()[:64]
    assert head[4:8] == b"ftyp" and b"avc1" in mp4.read_bytes()  # an ISO MP4 holding H.264


def one_line_error(capsys, argv, words):
    """train.py's main in this process: exit status 1 and one line naming the problem."""
    from train import main

    status, errors = main(argv), [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    return status == 1 and len(errors) == 1 and words in errors[0], errors


@pytest.mark.parametrize("arguments, words", [
    (["blender", "{usd}", "--out", "{tmp}/x.txt"], "must end in .blend"),
    (["blender", "{tmp}/missing.usd"], "no such USD file"),
    (["blender", "{tmp}/other.usda"], "not a warp_regail USD file"),
    (["blender", "{tmp}/garbage.usd"], "not a USD file USD can open"),
    (["render", "{usd}", "--out", "{tmp}/x.jpg"], "must end in .png, .gif, .mp4"),
    (["render", "{usd}", "--out", "{tmp}/x.mp4", "--size", "65", "48"], "even width and height"),
    (["render", "{usd}", "--out", "{tmp}/x.png", "--start", "64"], "outside the stage's frames 0..63"),
])
def test_bad_input_is_one_line(walk, tmp_path, capsys, arguments, words):
    Usd.Stage.CreateNew(str(tmp_path / "other.usda")).Save()
    (tmp_path / "garbage.usd").write_text("not a stage")
    ok, errors = one_line_error(capsys, [a.format(usd=walk.usd, tmp=tmp_path) for a in arguments], words)
    assert ok, errors


def test_missing_blender_python_is_one_line(walk, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("WARP_REGAIL_BLENDER_PYTHON", str(tmp_path / "no-python"))
    ok, errors = one_line_error(capsys, ["blender", walk.usd], "no Blender python")
    assert ok, errors
