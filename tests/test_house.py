"""The house's plan (issue 25): no import circle among mocap's modules (``kernels/`` and
``viewer/`` as ``mocap.kernels`` and ``mocap.viewer``), and the batch runs the library's
operations, never the command line."""

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import mocap
import mocap.edit
from mocap import ops
from mocap.batch import batch
from mocap.cli import main, sample_path
from mocap.edit import PlantFeet, Reach
from test_newcomer import TAIL

ROOT = Path(__file__).resolve().parents[1]
HOMES = {"mocap": ROOT / "mocap", "mocap.kernels": ROOT / "kernels", "mocap.viewer": ROOT / "viewer"}


def modules():
    """``{dotted name: path}`` of every module of the installed ``mocap``."""
    found = {}
    for package, folder in HOMES.items():
        for path in folder.rglob("*.py"):
            parts = [*path.relative_to(folder).with_suffix("").parts]
            name = ".".join([package, *parts[:-1]] + ([] if parts[-1] == "__init__" else [parts[-1]]))
            found[name] = path
    return found


def imported(path, name, known, everywhere=False):
    """The modules of ``known`` that the module ``name`` at ``path`` imports: at module level
    (not inside functions or classes, nor under ``if TYPE_CHECKING:``), or ``everywhere``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]

    def statements(body):
        for node in body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                yield node
            elif isinstance(node, ast.If) and not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                yield from statements(node.body + node.orelse)
            elif isinstance(node, ast.Try):
                yield from statements(node.body + node.orelse + node.finalbody + [s for h in node.handlers for s in h.body])

    tree = ast.parse(path.read_text())
    nodes = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))] if everywhere else statements(tree.body)
    out = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
            continue
        base = node.module or ""
        if node.level:
            base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1] + ([base] if base else []))
        for a in node.names:  # ``from mocap import kernels`` imports the module mocap.kernels
            out.add(f"{base}.{a.name}" if f"{base}.{a.name}" in known else base)
    return out & set(known)


def cycle(graph):
    """One import circle in ``graph`` ({module: modules it imports}) as a list, or None."""
    state, path = {}, []

    def visit(m):
        state[m] = "open"
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                return path[path.index(n):] + [n]
            if n not in state and (found := visit(n)):
                return found
        state[m] = "done"
        path.pop()
        return None

    return next((found for m in sorted(graph) if m not in state and (found := visit(m))), None)


def test_no_import_circle():
    known = modules()
    graph = {name: imported(path, name, known) - {name} for name, path in known.items()}
    assert len(graph) > 50 and "mocap.cli" in graph and "mocap.kernels.fk" in graph and "mocap.viewer.clip" in graph
    assert graph["mocap.batch.run"] >= {"mocap.batch.inputs", "mocap.batch.job"}  # (the parser sees the imports)
    assert cycle(graph) is None, " -> ".join(cycle(graph))
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]  # (and finds one where there is one)


def test_no_import_circle_counting_imports_inside_functions_nor_between_packages():
    """Deferred imports (``import`` inside a function, for start-up) make no circle either, module
    by module or between mocap's top-level modules and packages (``mocap.edit``, ``mocap.ops``,
    ``mocap.toolkit``, ...: a library module reaching back into ``mocap.ops`` was one)."""
    known = modules()
    graph = {name: imported(path, name, known, everywhere=True) - {name} for name, path in known.items()}
    assert cycle(graph) is None, " -> ".join(cycle(graph))

    def top(name):
        parts = name.split(".")
        return ".".join(parts[:3] if parts[1:2] in (["kernels"], ["viewer"]) else parts[:2])

    packages = {}
    for name, imports in graph.items():
        packages.setdefault(top(name), set()).update(top(m) for m in imports if top(m) != top(name))
    assert len(packages) > 20 and "mocap.edit" in packages and "mocap.ops" in packages
    assert cycle(packages) is None, " -> ".join(cycle(packages))


def test_the_batch_never_imports_the_command_line():
    """``mocap.batch`` calls ``mocap.ops``, not ``mocap.cli`` (not even inside a function); the
    command line imports the batch only inside ``mocap batch``."""
    known = modules()
    batch = {name for name in known if name == "mocap.batch" or name.startswith("mocap.batch.")}
    assert {name for name in batch if "mocap.cli" in imported(known[name], name, known, everywhere=True)} == set()
    assert any("mocap.ops" in imported(known[name], name, known, everywhere=True) for name in batch)
    assert not {m for m in imported(known["mocap.cli"], "mocap.cli", known) if m.startswith("mocap.batch")}
    tree = ast.parse(known["mocap.cli"].read_text())
    inside = {f.name for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)
              for node in ast.walk(f) if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mocap.batch")}
    assert inside == {"cmd_batch"}


ONE_FILE = {"info": ["info", "IN"], "fk": ["fk", "IN", "-o", "OUT"], "convert": ["convert", "IN", "OUT"],
            "edit": ["edit", "IN", "-o", "OUT"], "retarget": ["retarget", "IN", "-o", "OUT"], "render": ["render", "IN", "-o", "OUT"],
            "export": ["export", "IN", "-o", "OUT"], "trim": ["trim", "IN", "-o", "OUT"], "resample": ["resample", "IN", "-o", "OUT"],
            "mirror": ["mirror", "IN", "-o", "OUT"], "root-motion": ["root-motion", "IN", "-o", "OUT"],
            "smooth": ["smooth", "IN", "-o", "OUT"], "measure": ["measure", "IN"],
            "from-positions": ["from-positions", "IN", "-o", "OUT"]}
REQUIRED = {"trim": (["--frames", "1:5"], {"frames": slice(1, 5)}), "resample": (["--fps", "30"], {"fps": 30.0}),
            "root-motion": (["--in-place"], {"in_place": True})}  # flags an operation cannot go without, and what they set


def test_the_command_line_and_the_batch_take_the_operations_options():
    """One set of options and defaults, the op's signature (``mocap.ops.options``): every one
    reaches the one-file command and the batch (which has no ``force``) with the op's default."""
    from mocap import cli
    from mocap.batch.inputs import SUFFIXES

    p = cli.parser()
    for name, operation in ops.OPERATIONS.items():
        defaults = ops.options(operation)
        assert defaults and "output" not in defaults and "input" not in defaults, name
        flags, given = REQUIRED.get(name, ([], {}))
        parsed = vars(p.parse_args(ONE_FILE[name] + flags))
        defaults.update(given)
        assert {k: parsed[k] for k in defaults} == defaults, name
        if name in SUFFIXES:
            parsed = vars(p.parse_args(["batch", name, "IN", "-o", "OUT", *flags]))
            assert {k: v for k, v in parsed.items() if k not in cli.BATCH_ARGS} == {k: v for k, v in defaults.items() if k != "force"}
    assert set(SUFFIXES) <= set(ops.OPERATIONS)


TIMES = ("time_s", "frames_per_s")  # (the only figures of a report that differ between two runs)


def untimed(path):
    """A report without its times and the paths of the files it was written with."""
    return {k: v for k, v in json.loads(Path(path).read_text()).items() if k not in (*TIMES, "files")}


@pytest.mark.parametrize("humanoid", [True, False], ids=["walk", "no-mapping"])
def test_one_edit_four_ways_writes_the_same_bytes(tmp_path, capsys, humanoid):
    """``mocap edit``, ``mocap.edit.edit`` with ``mocap.save``, ``mocap.ops.edit`` and ``mocap
    batch edit`` write byte-identical clips and the same report, on a humanoid and on a skeleton
    no humanoid mapping fits (which ``mocap batch`` failed on: its report has no frame count)."""
    (tmp_path / "in").mkdir()
    clip = tmp_path / "in" / "clip.bvh"
    if humanoid:
        shutil.copy(sample_path(), clip)
        reach, flags, tasks = ("left_hand", 200, 260, (5.0, 16.0, 4.0)), ["--plant-feet"], [PlantFeet()]
    else:
        clip.write_text(TAIL)
        reach, flags, tasks = ("Tip", 10, 30, (1.0, 2.0, 0.0)), [], []
    effector, start, stop, xyz = reach
    argv = ["edit", clip, "--reach", f"{effector}@{start}:{stop}={','.join(map(str, xyz))}", *flags]
    assert main([str(a) for a in [*argv, "-o", tmp_path / "cli.bvh", "--report", tmp_path / "cli.json"]]) == 0
    capsys.readouterr()

    edited, _ = mocap.edit.edit(mocap.load(clip), [Reach(effector, xyz, start, stop), *tasks])
    mocap.save(edited, tmp_path / "python.bvh")
    done = ops.edit(clip, tmp_path / "ops.bvh", tmp_path / "ops.json", reach=[reach], plant_feet=humanoid)
    (row,) = batch("edit", [str(tmp_path / "in")], tmp_path / "out", reach=[reach], plant_feet=humanoid)

    expected = (tmp_path / "cli.bvh").read_bytes()
    for path in ("python.bvh", "ops.bvh", "out/clip.bvh"):
        assert (tmp_path / path).read_bytes() == expected, path
    assert untimed(tmp_path / "ops.json") == untimed(tmp_path / "out" / "clip.report.json") == untimed(tmp_path / "cli.json")
    assert done.outputs == (str(tmp_path / "ops.bvh"), str(tmp_path / "ops.json")) and done.met
    assert done.n_frames == row["n_frames"] == edited.n_frames and row["status"] == "ok"
    assert {k: v for k, v in done.headline.items() if k not in TIMES} == {k: v for k, v in row["headline"].items() if k not in TIMES}
    assert done.headline["reached"] == 1.0 and done.headline["unmet"] == 0


def test_a_python_caller_gets_the_commands_output_rules(tmp_path):
    """The checks live in the operations: an output onto an input is refused (the file
    untouched), options that do not go together are a ``UsageError``."""
    clip = tmp_path / "walk.bvh"
    shutil.copy(sample_path(), clip)
    before = clip.read_bytes()
    with pytest.raises(OSError, match="refusing to overwrite the input file"):
        ops.convert(clip, clip)
    with pytest.raises(OSError, match="refusing to overwrite the input file"):
        ops.edit(clip, tmp_path / "e.bvh", clip, plant_feet=True)
    with pytest.raises(ops.UsageError, match="--floor goes with --plant-feet"):
        ops.edit(clip, tmp_path / "e.bvh", floor=1.0)
    with pytest.raises(ops.UsageError, match="either --to"):
        ops.retarget(clip, tmp_path / "r.bvh")
    assert clip.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]
    done = ops.info(clip, tmp_path / "walk.json")
    assert json.loads((tmp_path / "walk.json").read_text()) == done.report and done.n_frames == done.report["n_frames"]


def test_the_benchmarks_collect():
    """Nothing else runs ``bench/`` in CI: a stale import there (of the bare kernels package, ``from mocap.cli import
    warm_up``) went unnoticed for a session each time."""
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "bench"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]



ALIASES = {"left_wrist": "left_hand", "right_wrist": "right_hand", "left_ankle": "left_foot", "right_ankle": "right_foot"}


def test_a_report_names_each_body_point_once(tmp_path):
    """One vocabulary (README, Conventions): the example script (roles, ``window``) and the same
    with the aliases and ``frames`` write the same file and report; in it every body point has one
    name, its role (as the CMU mapping file names its joint) or else its joint name, the file's
    name beside it as ``joint``."""
    from mocap.edit.script import examples

    text = examples()["reach_and_plant"].read_text()
    old = text.replace("window = [", "frames = [")
    for role, alias in ALIASES.items():
        old = old.replace(f'"{role}"', f'"{alias}"')
    assert old != text and "left_wrist" in text and "window = [" in text
    done = []
    for name, script in (("roles", text), ("aliases", old)):
        (tmp_path / f"{name}.toml").write_text(script)
        done.append(ops.edit(sample_path(), tmp_path / f"{name}.bvh", tmp_path / f"{name}.json", script=tmp_path / f"{name}.toml"))
    assert (tmp_path / "roles.bvh").read_bytes() == (tmp_path / "aliases.bvh").read_bytes()
    report = json.loads((tmp_path / "roles.json").read_text())
    roles = {v: k for k, v in mocap.humanoid.load_mapping(ROOT / "mocap" / "mappings" / "cmu.toml").joints.items()}
    roles |= {("Spine1",): "chest", ("Hips",): "pelvis"}  # the walk's lowest common ancestors of the arms, of the hips
    named = [(key, entry["joint"]) for key, entry in report["tasks"][0]["feet"].items()]
    named += [(report["tasks"][1]["effector"], report["tasks"][1]["joint"])]
    named += [(key, entry["joint"]) for part in ("limit_violations", "continuity") for key, entry in report[part].items()]
    names = {}
    for key, joint in named:
        names.setdefault(joint, set()).add(key)
    assert names["LeftFoot"] == {"left_ankle"} and names["LeftHand"] == {"left_wrist"} and names["LeftForeArm"] == {"left_elbow"}
    for joint, keys in names.items():
        assert keys == {next((r for n, r in roles.items() if joint in n), joint)}, joint
    assert [t["window"] for t in report["tasks"]] == [[0, 524], [220, 300], [200, 300]] and report["n_frames"] == 524
    assert set(report["collisions"]) == {"boxes", "shins", "left_arm_torso", "right_arm_torso"}
