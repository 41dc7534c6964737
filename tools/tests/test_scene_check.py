"""Tests of the Python scene validator (tools/hapticsim/scene_check.py) and of its agreement with the
C++ loader (hapticsim-scene-info) on the shipped scenes and on the crafted bad scenes."""

from __future__ import annotations

import math
import os
import random
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hapticsim import scene_check
from hapticsim.scene_check import SceneError, check_file, check_text, key_lines

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "host" / "scenes").glob("*.toml"))
BAD = sorted((ROOT / "host" / "mesh" / "tests" / "bad_scenes").glob("*.toml"))


def expectation(path: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    for line in path.read_text().splitlines():
        if not line.startswith("# "):
            break
        for tag in ("expect-key", "expect-line", "expect-text"):
            if line.startswith(f"# {tag}:"):
                out[tag] = line.split(":", 1)[1].strip()
        if line.startswith("# cpp-only"):
            out["cpp-only"] = "1"
    return out


def scene_info() -> Path | None:
    build = Path(os.environ.get("HAPTICSIM_BUILD_DIR", ROOT / "build" / "host"))
    if not build.is_absolute():
        build = ROOT / build
    exe = build / "host" / "mesh" / "hapticsim-scene-info"
    return exe if exe.is_file() else None


def test_there_are_scenes_and_bad_scenes() -> None:
    assert (ROOT / "host" / "scenes" / "default.toml") in SCENES
    assert len(SCENES) >= 3
    assert len(BAD) >= 20


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_shipped_scene_validates_in_python(path: Path) -> None:
    s = check_file(path)
    assert s.name
    assert s.objects


@pytest.mark.parametrize("path", [p for p in BAD if "cpp-only" not in expectation(p)], ids=lambda p: p.stem)
def test_bad_scene_error_names_file_line_and_key(path: Path) -> None:
    want = expectation(path)
    with pytest.raises(SceneError) as info:
        check_file(path)
    e = info.value
    assert e.file == str(path)
    assert e.line == int(want["expect-line"]), str(e)
    assert e.key == want.get("expect-key", ""), str(e)
    assert f"{path}:{want['expect-line']}: " in str(e)
    assert want["expect-text"] in str(e)


def run_cpp(exe: Path, scene: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(exe), str(scene)], capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_shipped_scene_validates_in_cpp(path: Path) -> None:
    exe = scene_info()
    if exe is None:
        pytest.skip("hapticsim-scene-info is not built (set HAPTICSIM_BUILD_DIR or build the host preset)")
    r = run_cpp(exe, path)
    assert r.returncode == 0, r.stderr
    assert "PASS" in r.stdout
    # The C++ side reports the same objects as the Python side.
    for name in check_file(path).objects:
        assert f"object '{name}'" in r.stdout


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_scene_fails_in_cpp_with_the_same_line_and_key(path: Path) -> None:
    exe = scene_info()
    if exe is None:
        pytest.skip("hapticsim-scene-info is not built (set HAPTICSIM_BUILD_DIR or build the host preset)")
    want = expectation(path)
    r = run_cpp(exe, path)
    assert r.returncode == 2, r.stdout + r.stderr
    prefix = f"{path}:{want['expect-line']}: "
    if want.get("expect-key"):
        prefix += want["expect-key"] + ": "
    assert prefix in r.stderr, r.stderr
    assert want["expect-text"] in r.stderr


def test_refuse_policy_failing_dt_exits_3_in_cpp(tmp_path: Path) -> None:
    exe = scene_info()
    if exe is None:
        pytest.skip("hapticsim-scene-info is not built (set HAPTICSIM_BUILD_DIR or build the host preset)")
    text = (ROOT / "host" / "scenes" / "grid.toml").read_text().replace("node_mass = 5e-4", "node_mass = 1e-7")
    p = tmp_path / "stiff.toml"
    p.write_text(text)
    check_file(p)  # still a valid scene for the schema
    r = run_cpp(exe, p)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "solver.dt" in r.stderr and "substeps >=" in r.stderr


def test_main_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert scene_check.main([str(SCENES[0])]) == 0
    bad = next(p for p in BAD if p.stem == "negative_ks")
    assert scene_check.main([str(SCENES[0]), str(bad)]) == 2
    assert "object[0].material.ks" in capsys.readouterr().err
    assert scene_check.main([]) == 2  # a bad command line
    missing = tmp_path / "nope.toml"
    assert scene_check.main([str(missing)]) == 2
    assert "cannot read the scene file" in capsys.readouterr().err


def test_key_lines_handles_toml_layouts() -> None:
    text = (
        "# comment with [brackets] and = signs\n"
        "[scene]\n"
        'name = "a # not a comment [x]"\n'
        "features = [\n"
        '  "deformation",  # first\n'
        '  "contact",\n'
        "]\n"
        "[[object]]\n"
        'mesh = { generator = "grid", nx = 2, translate = [1, 2, 3] }\n'
        "[object.material]\n"
        "ks = 1\n"
        "[[object]]\n"
        '"quoted key" = 5\n'
        "physics.gravity = 9.81\n"
        "[object.material]\n"
        "kd = 2\n"
    )
    lines = key_lines(text)
    assert lines["scene"] == 2
    assert lines["scene.name"] == 3
    assert lines["scene.features"] == 4
    assert lines["scene.features[0]"] == 5
    assert lines["scene.features[1]"] == 6
    assert lines["object[0]"] == 8
    assert lines["object[0].mesh"] == 9
    assert lines["object[0].mesh.nx"] == 9
    assert lines["object[0].mesh.translate[2]"] == 9
    assert lines["object[0].material"] == 10
    assert lines["object[0].material.ks"] == 11
    assert lines["object[1]"] == 12
    assert lines["object[1].quoted key"] == 13
    assert lines["object[1].physics.gravity"] == 14
    assert lines["object[1].material.kd"] == 16


BASE = (ROOT / "host" / "scenes" / "grid.toml").read_text()


@settings(max_examples=60, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_ks_accepted_iff_positive_and_finite(ks: float) -> None:
    text = BASE.replace("ks = 80.0", f"ks = {_toml_float(ks)}", 1)
    ok = math.isfinite(ks) and ks > 0
    if ok:
        check_text(text, "g.toml", ROOT / "host" / "scenes")
    else:
        with pytest.raises(SceneError, match=r"object\[0\]\.material\.ks"):
            check_text(text, "g.toml", ROOT / "host" / "scenes")


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=-2.0, max_value=3.0))
def test_kr_accepted_iff_in_half_open_unit_interval(kr: float) -> None:
    text = BASE.replace("kr = 1.0", f"kr = {_toml_float(kr)}", 1)
    if 0 < kr <= 1:
        check_text(text, "g.toml", ROOT / "host" / "scenes")
    else:
        with pytest.raises(SceneError, match=r"object\[0\]\.material\.kr"):
            check_text(text, "g.toml", ROOT / "host" / "scenes")


def _toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SCENES), st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(list("[]{}=#,.\"'\n 0-") + [""])),
                                         min_size=1, max_size=3))
def test_mutated_scenes_validate_or_fail_cleanly(path: Path, edits: list[tuple[int, str]]) -> None:
    text = path.read_text()
    for at, ch in edits:
        i = at % len(text)
        text = text[:i] + ch + text[i + 1 :]
    try:
        check_text(text, path.name, path.parent)
    except SceneError as e:
        assert str(e).startswith(path.name)


def test_python_and_cpp_agree_on_mutated_scenes(tmp_path: Path) -> None:
    """Random edits of the shipped scenes: both validators accept or both reject, and a schema error
    names the same line and key path in both. (Syntax errors come from two different TOML parsers,
    tomllib and toml++, so only their verdict is compared, not their line.)"""
    exe = scene_info()
    if exe is None:
        pytest.skip("hapticsim-scene-info is not built (set HAPTICSIM_BUILD_DIR or build the host preset)")
    import random
    import re
    import shutil

    shutil.copytree(ROOT / "host" / "scenes" / "meshes", tmp_path / "meshes")
    rng = random.Random(20261214)
    punct = list("[]{}=#,.\"'\n 0-") + [""]
    f = tmp_path / "mutated.toml"
    for _ in range(150):
        text = rng.choice(SCENES).read_text()
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            text = text[:i] + rng.choice(punct) + text[i + 1 :]
        f.write_text(text)
        try:
            check_file(f)
            py: tuple[str, int, str] | None = None
        except SceneError as e:
            py = ("syntax" if "TOML syntax error" in e.message else "schema", e.line, e.key)
        r = run_cpp(exe, f)
        if r.returncode in (0, 3):
            assert py is None, f"C++ accepted, Python: {py}\n{text}"
            continue
        assert r.returncode == 2, r.stderr
        assert py is not None, f"Python accepted, C++: {r.stderr}\n{text}"
        m = re.match(r"error: .*?:(\d+): (?:(\S+): )?", r.stderr)
        assert m, r.stderr
        if "TOML syntax error" in r.stderr:
            assert py[0] == "syntax", f"{py} vs {r.stderr}"
        else:
            assert (py[1], py[2]) == (int(m.group(1)), m.group(2) or ""), f"{py} vs {r.stderr}\n{text}"


# --------------------------------------------------------------------------------------------------
# OBJ meshes: the Python checker reads and validates them as the C++ loader does (same first error in
# the same words, same duplicate-vertex warning). The bad OBJ scenes above (empty, bad face indices,
# non-manifold, flipped, unused vertex) run through test_bad_scene_error_names_file_line_and_key.

MESHES = ROOT / "host" / "mesh" / "tests" / "bad_scenes" / "meshes"
DUPLICATE_WARNING = (
    "vertex 4 = (1, 0, 0): duplicate vertex; expected each vertex at its own position "
    "(vertex 2 is there too: faces on the two are not joined) (and 1 more)"
)


def obj_scene(obj: str, extra_mesh: str = "", features: str = '"deformation"', material: str = "") -> str:
    return (
        f'[scene]\nname = "obj"\nfeatures = [{features}]\n\n[solver]\ndt = 1e-3\n\n'
        f'[[object]]\nname = "body"\nmesh = {{ obj = "{obj}"{extra_mesh} }}\n\n'
        "[object.material]\nnode_mass = 1e-3\nks = 50.0\nkd = 0.1\nkr = 0.95\nhome_ks = 10.0\nhome_kd = 0.05\n" + material
    )


def test_duplicate_vertices_are_a_warning_naming_the_first_and_the_count(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    obj = MESHES / "duplicate_vertex.obj"
    scene = tmp_path / "dup.toml"
    scene.write_text(obj_scene(str(obj)))
    summary = check_file(scene)
    assert summary.warnings == [f"{obj}: {DUPLICATE_WARNING}"]
    assert scene_check.main(["-q", str(scene)]) == 0
    assert capsys.readouterr().err == f"warning: {obj}: {DUPLICATE_WARNING}\n"
    # Warned while reading, so also printed before an error that follows (as the C++ loader does).
    bowtie = tmp_path / "bowtie.obj"
    bowtie.write_text((MESHES / "duplicate_vertex.obj").read_text().replace("f 4 5 6", "f 4 5 3"))
    scene.write_text(obj_scene(str(bowtie)))
    assert scene_check.main([str(scene)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"warning: {bowtie}: vertex 4 = (1, 0, 0): duplicate vertex; expected each vertex at its own " \
                     "position (vertex 2 is there too: faces on the two are not joined) (and 1 more)"
    assert err[1].startswith(f"error: {scene}:10: object[0].mesh: invalid mesh: {bowtie}: object 'body': node 2 = ")
    assert "non-manifold node" in err[1]


def test_distinct_vertices_give_no_warning() -> None:
    for path in SCENES:
        assert check_file(path).warnings == []


@pytest.mark.parametrize("home", ["surface", "where_made"])
def test_cut_new_node_home_is_accepted_with_cutting(tmp_path: Path, home: str) -> None:
    scene = tmp_path / "cut.toml"
    scene.write_text(obj_scene(str(ROOT / "host" / "scenes" / "meshes" / "tetrahedron.obj"), extra_mesh=", scale = 0.05",
                               features='"deformation", "contact", "cutting"',
                               material=f'cut_force_threshold = 2.0\ncut_new_node_home = "{home}"\n'))
    assert check_file(scene).objects == ["body"]


def test_cut_new_node_home_must_be_a_string(tmp_path: Path) -> None:
    scene = tmp_path / "cut.toml"
    scene.write_text(obj_scene(str(ROOT / "host" / "scenes" / "meshes" / "tetrahedron.obj"),
                               features='"deformation", "contact", "cutting"', material="cut_new_node_home = 1\n"))
    with pytest.raises(SceneError) as info:
        check_file(scene)
    assert str(info.value) == (f"{scene}:19: object[0].material.cut_new_node_home: value 1 is not a string; "
                               "expected where a cut's new node rests ([0115])")
    exe = scene_info()
    if exe is not None:  # the C++ loader's words (its bad-value and missing-feature cases are bad_scenes/)
        assert run_cpp(exe, scene).stderr == f"error: {info.value}\n"


# OBJ texts both sides must judge alike: every branch of the reader and the validator, by hand.
CRAFTED_OBJS: dict[str, str] = {
    "welded_quad": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    "quad_polygon_and_groups": "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng x\nf 1/1/1 2/1/1 3/1/1 4/1/1\n",
    "relative_indices": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",
    "crlf_and_tabs": "v\t0 0 0\r\nv 1 0 0\r\nv 0 1 0\rf 1\t2 3 \r\n",
    "face_before_its_vertices": "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
    "two_vertex_face_dropped": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 2 3\n",
    "comment_in_face_line": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 # one face\n",
    "zero_texture_index": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/0 2/1 3/1\n",
    "zero_in_line_record": "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 0 1\nf 1 2 3\n",
    "negative_joint": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvw 0 -1 0.5\nf 1 2 3\n",
    "many_bad_indices": "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "".join(f"f 1 2 {k}\n" for k in range(4, 80)),
    "duplicate_face": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 3 2 1\n",
    "repeated_corner": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\nf 1 2 3\n",
    "collinear": "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
    "non_finite": "v 1e400 0 0\nv 1 0 0\nv 0 1 0\nv 0e500 -0e500 0\nf 1 2 3\nf 2 4 3\n",  # inf, -nan
    "odd_numbers": "v .5 -.25e1 +1.\nv 1.5e-3 2E2 -0\nv 3.x 7e 1e+\nf 1 2 3\n",
    "unused_and_isolated": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nv 8 8 8\nf 1 2 3\n",
    "bowtie_open_fans": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nf 1 2 3\nf 1 4 5\n",
    "two_tetrahedra_at_a_vertex": (
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv -1 0 0\nv 0 -1 0\nv 0 0 -1\n"
        "f 1 2 4\nf 1 4 3\nf 1 3 2\nf 2 3 4\nf 1 5 7\nf 1 7 6\nf 1 6 5\nf 5 6 7\n"
    ),
    "duplicates_in_a_soup": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv -0 0 0\nv 2 2 0\nf 1 2 3\nf 4 6 5\nf 7 8 6\n",
}


def _random_obj(rng: random.Random) -> str:
    """A small random OBJ text: a few vertices on a coarse lattice (so duplicates, collinear corners and
    shared edges are common), random faces with valid, relative, zero and out-of-range indices."""
    n = rng.randint(3, 7)
    lines = []
    for _ in range(n):
        lines.append("v " + " ".join(rng.choice(["0", "1", "-1", "0.5", "2", "1e-3", "-0", ".5"]) for _ in range(3)))
    for _ in range(rng.randint(1, 6)):
        k = rng.choice([3, 3, 3, 4, 2])
        idx = [rng.choice([rng.randint(1, n)] * 6 + [rng.randint(-n - 1, -1), 0, n + 1]) for _ in range(k)]
        lines.insert(rng.randint(0, len(lines)), "f " + " ".join(str(i) for i in idx))
    return rng.choice(["\n", "\r\n"]).join(lines) + "\n"


def _cpp_and_python(exe: Path, scene: Path, capsys: pytest.CaptureFixture[str]) -> tuple[tuple[int, str], tuple[int, str]]:
    r = run_cpp(exe, scene)
    capsys.readouterr()
    rc = scene_check.main(["-q", str(scene)])
    py = capsys.readouterr()
    assert py.out == ""
    return (0 if r.returncode == 3 else r.returncode, r.stderr), (rc, py.err)


def test_python_and_cpp_agree_on_bad_meshes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The same OBJ files through both checkers (the fixture meshes, the crafted texts above, random
    ones, some scaled and moved): the same verdict and the same stderr, word for word (warnings and
    the error, coordinates included)."""
    exe = scene_info()
    # The Python verdicts hold without a build; only the comparison needs the C++ tool.
    rng = random.Random(20261222)
    cases: list[tuple[str, str, str]] = [(p.stem, p.read_text(), "") for p in sorted(MESHES.glob("*.obj"))]
    cases += [(name, text, "") for name, text in CRAFTED_OBJS.items()]
    cases += [("scaled_" + name, text, ", scale = 1e-3, translate = [0.1, -0.2, 3]") for name, text in CRAFTED_OBJS.items()]
    cases += [(f"random_{i}", _random_obj(rng), "") for i in range(150)]
    verdicts = {True: 0, False: 0}
    for name, text, extra in cases:
        obj = tmp_path / f"{name}.obj"
        obj.write_text(text, newline="")
        scene = tmp_path / f"{name}.toml"
        scene.write_text(obj_scene(obj.name, extra_mesh=extra))
        rc = scene_check.main(["-q", str(scene)])
        err = capsys.readouterr().err
        assert rc in (0, 2) and "Traceback" not in err, err
        verdicts[rc == 0] += 1
        if exe is None:
            continue
        cpp, py = _cpp_and_python(exe, scene, capsys)
        assert py == cpp, f"{name}:\n{text}"
    assert verdicts[True] >= 10 and verdicts[False] >= 10, verdicts  # both verdicts are exercised
    if exe is None:
        pytest.skip("compared the verdicts of the Python checker only: hapticsim-scene-info is not built "
                    "(set HAPTICSIM_BUILD_DIR or build the host preset)")


def test_obj_inner_layer_makes_two_layers_joined_per_node_in_both_checkers(tmp_path: Path) -> None:
    # inner_depth on a closed OBJ organ: <name>/outer and <name>/inner, one connecting spring per node.
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "organ_cm.obj").write_text((ROOT / "host/scenes/meshes/organ_cm.obj").read_text())
    text = (ROOT / "host/scenes/organ_cm.toml").read_text()
    text = text.replace('features = ["deformation", "contact", "haptics"]',
                        'features = ["deformation", "contact", "layers", "haptics"]')
    text = text.replace('obj = "meshes/organ_cm.obj"', 'obj = "meshes/organ_cm.obj"\ninner_depth = 0.01\nconnector_ks = 20.0')
    scene = tmp_path / "layered.toml"
    scene.write_text(text)
    warnings: list[str] = []
    s = scene_check.check_text(scene.read_text(), str(scene), tmp_path, warnings)
    assert s.objects == ["organ/outer", "organ/inner"]
    # The 1 cm offset squeezes triangles in the organ's dent: warned about on the inner layer, not the outer one.
    assert [w for w in warnings if "organ/inner" in w and "10 degrees" in w], warnings
    assert not [w for w in warnings if "organ/outer" in w], warnings
    inner = dict(s.quality)["organ/inner"]
    assert inner.boundary_loops == 0 and inner.genus == 0 and inner.nodes == dict(s.quality)["organ/outer"].nodes
    exe = scene_info()
    if exe is None:
        pytest.skip("hapticsim-scene-info is not built (set HAPTICSIM_BUILD_DIR or build the host preset)")
    r = run_cpp(exe, scene)
    assert r.returncode == 0, r.stderr
    assert "object 'organ/outer'" in r.stdout and "object 'organ/inner'" in r.stdout
    assert "object 'organ/inner'" in r.stderr and "10 degrees" in r.stderr, r.stderr
    assert f"mesh-connecting springs 'organ/outer' <-> 'organ/inner': {inner.nodes}," in r.stdout, r.stdout
