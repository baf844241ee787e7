"""Registry tests: create/available/register, "did you mean", and entry-point plug-ins through a
fake distribution (``importlib.metadata.entry_points`` monkeypatched)."""

from __future__ import annotations

import importlib.metadata
import sys
import types

import numpy as np
import pytest

import planners
from planners import registry
from planners.base import Planner, positive_int
from suctionkit.errors import ConfigError, UnknownPlannerError
from suctionkit.grasp import SuctionGrasps

BUILTINS = {
    "planarity",
    "centroid",
    "planarity_centroid",
    "pc3d",
    "spring_stretch",
    "wrench_resistance",
    "robust_wrench_resistance",
    "gqcnn",
    "gqcnn_paper",
    "gqcnn_adv",
    "gqcnn_image",
    "gqcnn_centroid",
    "fc_gqcnn",
    "gqcnn_heap",
    "fc_gqcnn_heap",
}


class ConstantPlanner(Planner):
    """Test plug-in: one grasp straight down the optical axis, quality 0.5."""

    _parameter_constraints = {"num_candidates": positive_int()}

    def __init__(self, *, num_candidates: int = 1):
        self.num_candidates = num_candidates

    def _sample_candidates(self, obs, context, rng):
        return SuctionGrasps.from_arrays([[0, 0, 0.5]], [[0, 0, 1]], frame="camera")

    def _score(self, obs, context, grasps):
        return np.full(len(grasps), 0.5), {}


@pytest.fixture(autouse=True)
def clean_registry():
    registry.reload_plugins()
    yield
    registry.reload_plugins()


class FakeDist:
    def __init__(self, name):
        self.name = name


class FakeEntryPoint:
    """Quacks like importlib.metadata.EntryPoint."""

    def __init__(self, name, value, dist="fake-plugins"):
        self.name, self.value, self.group = name, value, registry.ENTRY_POINT_GROUP
        self.dist = FakeDist(dist)

    def load(self):
        module, _, attr = self.value.partition(":")
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj


@pytest.fixture
def fake_plugins(monkeypatch):
    """A fake installed distribution providing three plug-ins: one good, two broken."""
    mod = types.ModuleType("fake_suction_plugins")
    mod.ConstantPlanner = ConstantPlanner
    mod.NotAPlanner = object
    monkeypatch.setitem(sys.modules, "fake_suction_plugins", mod)
    eps = [
        FakeEntryPoint("constant", "fake_suction_plugins:ConstantPlanner"),
        FakeEntryPoint("broken_import", "no_such_module_xyz:Planner"),
        FakeEntryPoint("not_a_planner", "fake_suction_plugins:NotAPlanner"),
        FakeEntryPoint("planarity", "fake_suction_plugins:ConstantPlanner"),  # clashes
    ]
    calls = []

    def entry_points(**kwargs):
        calls.append(kwargs)
        return [ep for ep in eps if kwargs.get("group") == ep.group]

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    registry.reload_plugins()
    return calls


def test_builtins_are_listed_with_one_line_descriptions():
    names = planners.available()
    assert set(names) == BUILTINS
    assert list(names) == sorted(names)
    for name, desc in names.items():
        assert desc and "\n" not in desc, name
        spec = planners.get_spec(name)
        assert spec.source == "builtin"
        assert spec.requires_model == spec.load().requires_model


def test_unknown_name_suggests_the_closest():
    with pytest.raises(UnknownPlannerError, match=r"did you mean 'planarity_centroid'"):
        planners.create("planarity_centriod")
    with pytest.raises(UnknownPlannerError, match=r"unknown planner 'zzz' \(registered: centroid"):
        planners.create("zzz")
    assert issubclass(UnknownPlannerError, ValueError)


def test_register_class_and_lazy_string(monkeypatch):
    planners.register("constant", ConstantPlanner, description="always 0.5")
    assert planners.available()["constant"] == "always 0.5"
    p = planners.create("constant", num_candidates=3)
    assert isinstance(p, ConstantPlanner) and p.name == "constant" and p.num_candidates == 3
    with pytest.raises(ConfigError, match="already registered"):
        planners.register("constant", ConstantPlanner)
    planners.register("constant", ConstantPlanner, overwrite=True)
    assert planners.available()["constant"].startswith("Test plug-in")  # docstring line

    # A lazy "module:attr" entry point is not imported until it is needed.
    mod = types.ModuleType("lazy_planner_mod")
    mod.ConstantPlanner = ConstantPlanner
    monkeypatch.setitem(sys.modules, "lazy_planner_mod", mod)
    spec = planners.register("lazy", "lazy_planner_mod:ConstantPlanner", description="lazy one")
    assert spec.entry_point == "lazy_planner_mod:ConstantPlanner"
    assert isinstance(planners.create("lazy"), ConstantPlanner)
    planners.unregister("lazy")
    assert "lazy" not in planners.available()


def test_register_rejects_bad_names_and_targets():
    with pytest.raises(ConfigError, match="name 'Bad-Name' is invalid"):
        planners.register("Bad-Name", ConstantPlanner)
    with pytest.raises(ConfigError, match="not a planners.Planner subclass"):
        planners.register("not_planner", dict)
    planners.register("bad_string", "no_colon_here")
    with pytest.raises(ConfigError, match="'module:attr'"):
        planners.create("bad_string")


def test_entry_point_plugins_load_and_broken_ones_are_skipped(fake_plugins):
    with pytest.warns(RuntimeWarning) as record:
        names = planners.available()
    assert fake_plugins == [{"group": "suctionkit.planners"}]
    assert "constant" in names and names["constant"].startswith("Test plug-in")
    assert "broken_import" not in names and "not_a_planner" not in names
    messages = " | ".join(str(w.message) for w in record)
    assert "broken_import" in messages and "no_such_module_xyz" in messages
    assert "not_a_planner" in messages and "not a planners.Planner subclass" in messages
    assert "'planarity'" in messages and "clashes" in messages
    # The built-in keeps its name; the plug-in's spec records its distribution.
    assert planners.get_spec("planarity").source == "builtin"
    assert planners.get_spec("constant").source == "fake-plugins"
    assert planners.get_spec("constant").requires_model is False
    plan = planners.create("constant").plan(_tiny_observation(), rng=0)
    assert plan.quality == 0.5 and plan.planner == "constant"


def test_plugin_spec_entry_point(monkeypatch):
    mod = types.ModuleType("spec_plugins")
    mod.SPEC = planners.PlannerSpec("ignored", ConstantPlanner, "from a spec")
    monkeypatch.setitem(sys.modules, "spec_plugins", mod)
    monkeypatch.setattr(
        importlib.metadata,
        "entry_points",
        lambda **kw: [FakeEntryPoint("from_spec", "spec_plugins:SPEC", dist="spec-dist")],
    )
    registry.reload_plugins()
    assert planners.available()["from_spec"] == "from a spec"
    assert planners.get_spec("from_spec").source == "spec-dist"


def test_failing_entry_point_listing_does_not_break_the_registry(monkeypatch):
    def boom(**kw):
        raise RuntimeError("metadata is corrupt")

    monkeypatch.setattr(importlib.metadata, "entry_points", boom)
    registry.reload_plugins()
    with pytest.warns(RuntimeWarning, match="metadata is corrupt"):
        names = planners.available()
    assert set(names) == BUILTINS


def _tiny_observation():
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.image import DepthImage

    cam = CameraIntrinsics(100.0, 100.0, 3.5, 2.5, 8, 6)
    return planners.Observation(DepthImage(np.full((6, 8), 0.5, np.float32), cam))
