"""The browser for a room full of people (issue 20): no plot of a signal that is flat to
rounding (drawn flat at its value, in the handouts' figure and the browser's alike), the
planner's controls in the Planner tab, and a camera that frames the vehicles (and the map)
when the model (or map) changes."""

from __future__ import annotations

import contextlib
import io
import math
from types import SimpleNamespace

import numpy as np
import pytest

import models
from conftest import make_session
from workbench.apps.bench.probe import Probe
from workbench.apps.gui import scene as gs
from workbench.apps.gui.panels import TITLES
from workbench.apps.gui.settings.vehicle import default_scenario
from workbench.apps.server import start
from workbench.engine import closed_loop as engine
from workbench.engine.scenario import Scenario
from workbench.reports.plots import FLAT_FLOORS, flat_level, response_figure

FLAT_IN_AN_X_STEP = ("y", "psi", "U2", "U4")
"""What a quadrotor's step in x leaves at hover (the issue's list)."""


class _Noisy:
    """A run as response_figure reads it, whose y and U2 are floating-point noise around 0
    and whose x moves: what the issue saw, made certain (a real run's noise depends on the
    CPU's rounding)."""

    def __init__(self) -> None:
        self.model = models.get("quadrotor")
        t = np.linspace(0.0, 10.0, 501)
        self.sim = SimpleNamespace(t=t)
        self.scenario = SimpleNamespace(name="noisy")
        self._x = np.zeros((len(t), len(self.model.state_names)))
        self._x[:, self.model.state_index("x")] = 1 - np.exp(-t)
        self._x[:, self.model.state_index("y")] = 6e-17 * np.sin(7 * t)
        self._x[:, self.model.state_index("theta")] = 1e-9 * np.cos(t)  # rad: 5.7e-8 deg
        self._u = np.zeros((len(t), len(self.model.input_names)))
        self._u[:, self.model.input_index("U1")] = 4.9 + 1e-3 * np.sin(t)
        self._u[:, self.model.input_index("U2")] = -3e-17 * np.cos(3 * t)

    def state(self, name: str) -> np.ndarray:
        return self._x[:, self.model.state_index(name)]

    def input(self, name: str) -> np.ndarray:
        return self._u[:, self.model.input_index(name)]


def _traces(fig) -> dict[str, np.ndarray]:
    """Each subplot's first trace's y values, by the subplot's signal name (a plotly
    Figure, or the browser's figure: plain plotly data)."""
    if hasattr(fig, "layout"):  # plotly.graph_objects.Figure
        pairs = [(t.yaxis, t.y) for t in fig.data]
        titles = [a.text for a in fig.layout.annotations]
    else:
        pairs = [(t.get("yaxis", "y"), t["y"]) for t in fig.data]
        titles = [a["text"] for a in fig.spec["layout"]["annotations"]]
    names = [t.split(" (")[0] for t in titles]
    out: dict[str, np.ndarray] = {}
    for axis, y in pairs:
        out.setdefault(names[int(axis[1:] or 1) - 1], np.asarray(y, float))
    return out


def test_noise_below_the_floor_is_drawn_flat_at_its_value():
    y = _traces(response_figure([_Noisy()], states=["x", "y", "theta"], inputs=["U1", "U2"]))
    assert np.all(y["y"] == 0.0) and np.all(y["U2"] == 0.0)  # at the value, no "-0" wiggles
    assert np.all(y["theta"] == 0.0)  # 5.7e-8° spans less than a micro-degree
    assert np.ptp(y["x"]) > 0.9 and np.ptp(y["U1"]) > 1e-3  # real motion stays as it is


def test_the_floor_is_per_unit_and_only_noise_is_flattened():
    assert FLAT_FLOORS["m"] == 1e-9 and FLAT_FLOORS["deg"] == 1e-6
    assert flat_level([np.array([1.5 + 1e-12, 1.5 - 1e-12])], 1e-9) == pytest.approx(1.5)
    assert flat_level([np.array([0.0, 2e-9])], 1e-9) is None  # two nanometres: drawn
    assert flat_level([np.array([-1e-17, 0.0])], 1e-9) == 0.0
    assert math.copysign(1.0, flat_level([np.array([-1e-17, -2e-17])], 1e-9)) == 1.0
    # an axis is flat only when all its traces are (an overlaid vehicle that moves keeps it)
    assert flat_level([np.zeros(5), np.array([0.0, 0.3])], 1e-9) is None
    assert flat_level([np.array([0.0, np.nan])], 1e-9) is None  # a diverged run as it is
    assert flat_level([], 1e-9) is None


@pytest.fixture(scope="module")
def x_step():
    scn = default_scenario("quadrotor_appendage")
    scn["duration"] = 4.0
    return engine.run(Scenario.from_dict(scn))


def test_a_quadrotor_x_step_plots_its_hover_signals_flat(x_step):
    r = x_step
    assert r.status == "ok" and r.scenario.reference == {"x": 1.0}
    y = _traces(response_figure([r]))
    for name in FLAT_IN_AN_X_STEP:
        assert np.ptp(y[name]) == 0.0, name
    hover = r.model.hover()[1][r.model.input_index("U1")]
    assert np.ptp(y["x"]) > 0.5 and np.ptp(y["theta"]) > 1.0 and np.ptp(y["U1"]) > 0.01
    assert abs(y["U1"][-1] - hover) < 0.05


def test_the_browser_plots_them_flat_too(server):
    s = make_session(server, "quadrotor_appendage", duration=4.0)
    try:
        y = _traces(s.panels.results.plot.figure)
        for name in FLAT_IN_AN_X_STEP:
            assert np.ptp(y[name]) == 0.0, name
        assert np.ptp(y["x"]) > 0.5
    finally:
        s.close()


def test_the_planner_tab_holds_the_planners_controls():
    """What the browser receives: the planner's controls sit in the results panel's
    Planner tab (with its summary), none of them in the left panel."""
    with contextlib.redirect_stdout(io.StringIO()):
        srv, app = start(port=0)
    try:
        with Probe(f"ws://127.0.0.1:{srv.get_port()}") as tab:
            tab.wait_for("Run Monte Carlo batch")
            tab.wait_for("Q·x")
            with tab._cond:
                elements = dict(tab.elements)
            tabs = {cid: label for e in elements.values() if "_tab_labels" in e.props
                    for label, cid in zip(e.props["_tab_labels"], e.props["_tab_container_ids"])}
            assert {"Response", "Planner", "Design study", "Lessons"} <= set(tabs.values())

            def tab_of(label: str) -> str | None:
                container = next(e for e in elements.values() if e.label == label).container
                while container not in tabs:
                    parent = elements.get(container)
                    if parent is None:
                        return None  # the left (main) panel
                    container = parent.container
                return tabs[container]
            for label in ("map", "vehicle", "graph seed", "Regenerate graph", "start (x, z)",
                          "Run plan (A-MPC flight)", "Monte Carlo runs per angle",
                          "Run Monte Carlo batch", "Cancel planner job"):
                assert tab_of(label) == "Planner", label
            assert tab_of("Q·x") is None and tab_of("Follow presenter") is None
            assert tab_of("lesson") == "Lessons" and tab_of("Run design study") == \
                "Design study"
    finally:
        app.stop(), srv.stop()


def _inside_view(position, look_at, points, half_angle_deg: float = 25.0) -> bool:
    """Whether every point lies within ``half_angle_deg`` of the camera's line of sight."""
    axis = np.subtract(look_at, position)
    axis /= np.linalg.norm(axis)
    rays = np.asarray(points, float) - position
    cos = rays @ axis / np.linalg.norm(rays, axis=1)
    return bool(np.all(cos >= math.cos(math.radians(half_angle_deg))))


def test_the_vehicle_camera_frames_the_paths_it_is_given():
    step = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.full(50, 1.5)])
    position, look_at = gs.vehicle_camera(step)
    assert look_at == pytest.approx((0.5, 0.0, 1.5))
    assert _inside_view(position, look_at, step)
    far = step * [8, 1, 1] + [0, 1.2, 0]  # a longer flight, shifted: framed from farther
    position_far, look_far = gs.vehicle_camera(far)
    assert look_far == pytest.approx((4.0, 1.2, 1.5))
    assert np.linalg.norm(np.subtract(position_far, look_far)) > \
        2 * np.linalg.norm(np.subtract(position, look_at))
    assert _inside_view(position_far, look_far, far)


class _Browser:
    """A viser client as a session uses it, with a camera to read back."""

    def __init__(self, server) -> None:
        self.client_id, self.gui, self.scene = 0, server.gui, server.scene
        self.camera = SimpleNamespace(position=None, look_at=None)
        self.local_storage = SimpleNamespace(set_item=lambda *a: None)

    def add_notification(self, *a, **kw):
        return None


def test_a_new_model_or_map_is_framed_by_the_camera(server):
    browser = _Browser(server)
    s = make_session(server, client=browser)
    try:
        first = (browser.camera.position, browser.camera.look_at)
        assert first[1] is not None  # the first run is framed
        s.panels.vehicle.model.value = TITLES["quadrotor_appendage"]
        assert s.wait_idle(60) and s.result.model.name == "quadrotor_appendage", s.message
        position, look_at = browser.camera.position, browser.camera.look_at
        assert (position, look_at) != first
        (track, _, _), = s.tracks()
        body = track.body_position + [0.0, 0.0, gs.VEHICLE_HEIGHT]
        assert _inside_view(position, look_at, body)
        # another map in the planner's view: the camera frames the map
        s.set_view("planner")
        s.panels.planner.map.value = "wall_window"
        assert s.wait_idle(60) and s.planner.omap.name == "wall_window", s.message
        assert (browser.camera.position, browser.camera.look_at) == \
            gs.map_camera(s.planner.omap.bounds)
        s.panels.planner.map.value = "thesis"  # a planar map: square on, all of it in view
        assert s.wait_idle(60) and s.planner.omap.dim == 2
        b = s.planner.omap.bounds
        corners = [(x, 0.0, z) for x in b[:2] for z in b[2:]]
        assert _inside_view(browser.camera.position, browser.camera.look_at, corners)
    finally:
        s.close()
