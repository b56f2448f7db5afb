"""The import graph of ``pose2robot/``, read statically (ast): layers point one way, nothing imports in a circle.

Every ``import`` / ``from ... import`` of a ``pose2robot`` module counts, wherever it stands (module level,
inside a function, under ``TYPE_CHECKING``): a lazy import is still a dependency.

**Layers**, lowest first (docs/conventions.md, "Layers"). The pipeline stages come in their data order,
then the front ends. A module may import its own unit and any lower layer; importing a higher layer is
allowed only through an entry of ``ADAPTERS``, each with its reason::

    0 foundation   errors, resources, vecmath, pose2robot (the package root),
                   twins.urdf, twins.kinematics, twins.axis_limits   (robot-model building blocks)
    1 inputs       vision, sequences          image / motion capture -> skeleton
    2 twins.human                              skeleton -> human twin
    3 mapping                                  human twin -> YuMi joint targets
    4 metrics                                  MPJPE / PCK / type I (read skeletons, twins and the mapping)
    5 twins.yumi                               YuMi twin (URDF, limits, FK)
    6 plc                                      targets -> PLC
    7 robots                                   robot profiles: model + mapping + transport (YuMi, NAO, InMoov)
    8 motion                                   joint trajectories: online limits, time functions, optimisation
    9 pipeline, verdict                        composition root of one transfer; its ok / uncertain verdict
    10 viewer      11 reports    12 service    13 cli, __main__
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pose2robot"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "resources", "vecmath", "", "twins.urdf", "twins.kinematics", "twins.axis_limits"),
    ("vision", "sequences"),
    ("twins.human",),
    ("mapping",),
    ("metrics",),
    ("twins.yumi",),
    ("plc",),
    ("robots",),
    ("motion",),
    ("pipeline", "verdict"),
    ("viewer",),
    ("reports",),
    ("service",),
    ("cli", "__main__"),
)

#: (importing module prefix, imported module prefix) -> why a lower layer may import that higher one.
ADAPTERS: dict[tuple[str, str], str] = {
    ("vision", "twins.human.joints"): "the 15-joint vocabulary the vision stage writes its skeletons in",
    ("vision", "twins.human.skeleton"): "the stage's output type (PoseEstimate.skeleton)",
    ("vision", "twins.human.hands"): "the skeleton's optional hand points (JSON form, validation) BlazePose fills",
    ("sequences", "twins.human.joints"): "the 15-joint vocabulary motion capture is converted to",
    ("sequences", "twins.human.skeleton"): "the one length-unit table (UNIT_TO_M)",
    ("vision.synth", "twins.human"): "synthetic training images are rendered from posed human twins",
    ("mapping", "twins.yumi"): "the mapping solves the YuMi twin's arm joints: it bridges the two twins",
    ("vision.skeleton3d", "twins.human.frames"): "the stage writes its 3D output in the twin's body frame",
    ("vision.blazepose.hands", "twins.human.frames"): "hand points go into the same body frame as the joints",
    ("vision.training.evaluate", "metrics"): "evaluation scores with the project's one metric definitions",
    ("vision.training.blazepose.finetune", "metrics"): "fine-tuning validates with the project's one PCK definition",
    ("vision.training.blazepose.composite", "metrics"): "two-person composites are scored with the project's one PCK",
    ("sequences.temporal", "mapping"): "the sequence wrapper of the stateless per-frame mapping (warm start)",
    ("sequences.temporal", "twins.yumi"): "its rate limit and clipping use the YuMi twin's speed and limits",
}

#: Upward imports that another branch of issue 11 removes; each entry must go when that lands.
PENDING: dict[tuple[str, str], str] = {}


def module_name(path: Path) -> str:
    """``pose2robot/twins/human/model.py`` -> ``twins.human.model``; a package's ``__init__`` is the package."""
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_package(name: str) -> bool:
    return (PACKAGE.joinpath(*name.split(".")) / "__init__.py").exists() if name else True


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """The pose2robot modules (names as :func:`module_name`) that the file at ``path`` imports."""
    here = module_name(path)
    package = here if _is_package(here) else here.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names = [_local(a.name) for a in node.names]
            out.update(n for n in names if n is not None and n in known)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from . import x, from ..y import z
                base = package.split(".") if package else []
                base = base[: len(base) - (node.level - 1)]
                base_name: str | None = ".".join(base + ([node.module] if node.module else []))
            else:
                base_name = _local(node.module or "")
            if base_name is None:
                continue
            # `from pose2robot.viewer import build, scene` imports the submodules; otherwise the module itself
            subs = {f"{base_name}.{a.name}".lstrip(".") for a in node.names} & known
            out.update(subs or ({base_name} & known))
    out.discard(here)
    return out


def _local(name: str) -> str | None:
    """``pose2robot.x.y`` -> ``x.y``, ``pose2robot`` -> ``""``; None for other packages."""
    if name == "pose2robot":
        return ""
    return name.removeprefix("pose2robot.") if name.startswith("pose2robot.") else None


def import_graph() -> dict[str, set[str]]:
    files = sorted(PACKAGE.rglob("*.py"))
    known = {module_name(f) for f in files}
    return {module_name(f): imported_modules(f, known) for f in files}


def layer_of(module: str) -> int:
    """Index in ``LAYERS`` of the layer whose unit is the longest prefix of ``module``."""
    best, best_len = None, -1
    for rank, units in enumerate(LAYERS):
        for unit in units:
            if _within(module, unit) and len(unit) > best_len:
                best, best_len = rank, len(unit)
    if best is None:
        raise AssertionError(f"module pose2robot.{module} is in no layer; add its package to LAYERS")
    return best


def _within(module: str, prefix: str) -> bool:
    return prefix == "" or module == prefix or module.startswith(prefix + ".")


def _allowance(importer: str, imported: str, table: dict[tuple[str, str], str]) -> tuple[str, str] | None:
    for key in table:
        if _within(importer, key[0]) and key[0] != "" and _within(imported, key[1]):
            return key
    return None


def upward_imports(graph: dict[str, set[str]]) -> tuple[list[str], set[tuple[str, str]]]:
    """Imports of a higher layer not covered by ``ADAPTERS`` or ``PENDING``, and the table keys used."""
    bad, used = [], set()
    for importer, targets in sorted(graph.items()):
        for imported in sorted(targets):
            if layer_of(imported) <= layer_of(importer):
                continue
            key = _allowance(importer, imported, ADAPTERS) or _allowance(importer, imported, PENDING)
            if key is None:
                bad.append(
                    f"pose2robot.{importer} (layer {LAYERS[layer_of(importer)]}) imports pose2robot.{imported} "
                    f"(higher layer {LAYERS[layer_of(imported)]})"
                )
            else:
                used.add(key)
    return bad, used


def cycles(graph: dict[str, Iterable[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan), each sorted; sorted by first name."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def unit_of(module: str) -> str:
    """The package a module belongs to for the package-level graph (``twins`` splits into its two twins)."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "twins" and len(parts) > 1 else parts[0]


def unit_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for importer, targets in graph.items():
        out.setdefault(unit_of(importer), set()).update(unit_of(t) for t in targets if unit_of(t) != unit_of(importer))
    return out


# ---- the checks on the real tree ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_the_graph_is_read(graph: dict[str, set[str]]) -> None:
    """Guards the checks below against reading nothing: known edges of each kind are found."""
    assert "twins.human.skeleton" in graph["mapping.retarget"]  # plain from-import
    assert "reports.html" in graph["reports.single"]  # `from pose2robot.reports import html`
    assert "viewer.meshcat_view" in graph["reports.single"]  # lazy import inside a function
    assert "vision.backend" in graph["pipeline"]  # TYPE_CHECKING import
    assert len(graph) > 100


def test_every_module_is_in_a_layer(graph: dict[str, set[str]]) -> None:
    for module in graph:
        layer_of(module)


def test_no_module_imports_a_higher_layer_except_through_documented_adapters(graph: dict[str, set[str]]) -> None:
    bad, _ = upward_imports(graph)
    assert not bad, "upward imports (add an ADAPTERS entry with its reason only if it is one):\n" + "\n".join(bad)


def test_every_adapter_and_pending_entry_is_still_used(graph: dict[str, set[str]]) -> None:
    _, used = upward_imports(graph)
    stale = [f"{a} -> {b}" for a, b in (*ADAPTERS, *PENDING) if (a, b) not in used]
    assert not stale, f"remove these entries of ADAPTERS / PENDING, nothing needs them any more: {stale}"


def _without_pending(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    return {m: {t for t in ts if _allowance(m, t, PENDING) is None} for m, ts in graph.items()}


def test_no_import_cycles_between_modules(graph: dict[str, set[str]]) -> None:
    assert cycles(_without_pending(graph)) == []


def test_no_import_cycles_between_packages(graph: dict[str, set[str]]) -> None:
    """(The PENDING edges are left out: they close the reports <-> viewer cycle until they go.)"""
    assert cycles(unit_graph(_without_pending(graph))) == []


#: The modules outside ``vision.training`` that may import it, each with its reason: the training side is
#: never reached from ``estimate`` (tests/vision/test_runtime_imports.py runs it) or any other run-time path.
TRAINING_FRONT_ENDS: dict[str, str] = {
    "cli.vision_cmds": "`train` and `evaluate` import it lazily, inside their own functions",
    "vision.synth.appearance": "render backgrounds cut from LSPET photos (BackgroundBank.from_lspet, lazily)",
}


def test_only_training_front_ends_import_the_training_side(graph: dict[str, set[str]]) -> None:
    importers = {m for m, ts in graph.items() if not _within(m, "vision.training")
                 and any(_within(t, "vision.training") for t in ts)}  # fmt: skip
    assert importers - set(TRAINING_FRONT_ENDS) == set(), "run-time modules import vision.training"
    assert set(TRAINING_FRONT_ENDS) - importers == set(), "stale TRAINING_FRONT_ENDS entries"


def test_reports_do_not_load_meshcat_or_zmq_at_import() -> None:
    """reports -> viewer is one-way, and meshcat (with zmq) loads only when a report writes scene.html."""
    code = (
        "import sys\n"
        "import pose2robot.reports.batch, pose2robot.reports.single, pose2robot.reports.figures\n"
        "import pose2robot.viewer.build, pose2robot.pipeline\n"
        "print(sorted(m for m in ('meshcat', 'zmq', 'torch') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "[]"


# ---- the checker itself, on made-up graphs ---------------------------------------------------------------


def test_checker_reports_an_upward_import_and_accepts_a_documented_adapter() -> None:
    graph = {"twins.human.model": {"mapping.retarget"}, "mapping.ik": {"twins.yumi.model"}, "plc.client": set()}
    bad, used = upward_imports(graph)
    assert len(bad) == 1 and bad[0].startswith("pose2robot.twins.human.model (layer ('twins.human',))")
    assert used == {("mapping", "twins.yumi")}


def test_checker_finds_cycles() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert cycles(unit_graph({"vision.x": {"sequences.y"}, "sequences.y": {"vision.z"}})) == [["sequences", "vision"]]


def test_relative_and_submodule_imports_are_resolved(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "pose2robot"
    (pkg / "reports").mkdir(parents=True)
    for name in ("__init__.py", "errors.py", "reports/__init__.py", "reports/html.py", "reports/single.py"):
        (pkg / name).write_text("")
    (pkg / "reports" / "single.py").write_text("from . import html\nfrom ..errors import X\nimport numpy\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    known = {module_name(f) for f in pkg.rglob("*.py")}
    assert imported_modules(pkg / "reports" / "single.py", known) == {"reports.html", "errors"}
