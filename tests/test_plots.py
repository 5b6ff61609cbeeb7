"""Figures 2-4: the returned Figure objects show the paper's panels with the run's data.

The checks read the data back from the artists (not pixels) and compare it with facts computed
here a second way (norms from θ_d − θ, ½ θ̇ᵀ M θ̇ from Pinocchio's CRBA, N_1 = M_11, u_N = θ̇_N)
or stated in the paper (θi, θf, |θ̇_d|max = 5.89 rad/s, ‖Υ⁻¹‖ > 1, K_GVC < K_CL after t_f).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin import load_robot, paper_scenario, plots, run
from gvc_pin.controllers import Recorded, style
from gvc_pin.scenario import default_scenario
from gvc_pin.simulate import SimulationResult

URDF = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"
REFERENCE_GIDS = {"t_f", "one", "zero", "legend", "limit"}
LOG_PANELS = {"figure2": {3}, "figure3": {0}, "figure4": {3}, "comparison": {0, 1, 2}}
THETA_I = np.array([np.pi / 3, np.pi, -np.pi / 2])
THETA_F = np.array([-2 * np.pi / 3, 0.0, np.pi / 2])
GVC, CL = style("gvc").label, style("classical").label


@pytest.fixture(scope="module")
def paper():
    robot = load_robot(URDF)
    return robot, run(robot, paper_scenario())


@pytest.fixture(scope="module")
def figs(paper):
    return plots.figures(paper[1], t_f=1.0, names=("figure2", "figure3", "figure4", "comparison"))


def data_lines(ax):
    """The lines carrying data (not t_f markers, reference lines or legend proxies)."""
    return [ln for ln in ax.get_lines() if ln.get_gid() not in REFERENCE_GIDS]


def line(ax, label):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return np.asarray(found.get_xdata(), float), np.asarray(found.get_ydata(), float)


def test_every_figure_is_four_titled_panels_with_units_legends_and_size(figs):
    assert list(figs) == ["figure2", "figure3", "figure4", "comparison"]
    for fig in figs.values():
        assert len(fig.axes) == 4
        width, height = fig.get_size_inches() * fig.dpi
        assert width >= 1200 and height >= 900
        for letter, ax in zip("abcd", fig.axes, strict=True):
            assert ax.get_title().startswith(f"({letter})")
            assert "[" in ax.get_xlabel() and "]" in ax.get_xlabel()
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()
            assert ax.get_legend() is not None


def test_log_scale_panels_are_log_and_the_others_linear(figs):
    for name, fig in figs.items():
        scales = [ax.get_yscale() for ax in fig.axes]
        assert [i for i, s in enumerate(scales) if s == "log"] == sorted(LOG_PANELS[name])


def test_time_panels_have_one_point_per_step_and_mark_t_f(paper, figs):
    _, results = paper
    t, n = results["gvc"].t, 3
    expected = {  # data lines per panel for n = 3 joints
        "figure2": [2 * n, n, n, 2],
        "figure3": [2, 2 * n, 2 * n, n],
        "figure4": [1, 2 * n, n + 1, 2],
        "comparison": [2, 2, 2, 2],
    }
    for name, fig in figs.items():
        for i, ax in enumerate(fig.axes):
            lines = data_lines(ax)
            assert len(lines) == expected[name][i], (name, i)
            for ln in lines:
                assert len(ln.get_xdata()) == len(t) == 601
                assert len(ln.get_ydata()) == len(t)
            marks = [ln for ln in ax.get_lines() if ln.get_gid() == "t_f"]
            assert marks, f"{name} panel {i} does not mark t_f"
            if ax.get_xlabel().startswith("time"):
                np.testing.assert_array_equal(lines[0].get_xdata(), t)
                assert list(marks[0].get_xdata()) == [1.0, 1.0]


def test_figure2a_shows_the_papers_quintic(figs):
    ax = figs["figure2"].axes[0]
    for k in range(3):
        _, q = line(ax, rf"$\theta_{{d,{k + 1}}}$")
        t, v = line(ax, rf"$\dot\theta_{{d,{k + 1}}}$")
        assert q[0] == pytest.approx(THETA_I[k]) and q[-1] == pytest.approx(THETA_F[k])
        assert np.abs(v).max() == pytest.approx(5.89, abs=0.005)  # Section 4: |θ̇_k max| = 5.89 rad/s
        assert t[np.argmax(np.abs(v))] == pytest.approx(0.5)


def test_figure2_errors_and_norms_are_theta_d_minus_theta(paper, figs):
    _, results = paper
    b, c, d = figs["figure2"].axes[1:]
    for ax, r in ((b, results["gvc"]), (c, results["classical"])):
        for k in range(3):
            _, e = line(ax, rf"$\tilde\theta_{{{k + 1}}}$")
            np.testing.assert_allclose(e, r.q_des[:, k] - r.q[:, k], rtol=0, atol=1e-15)
    for name, r in results.items():
        _, norm = line(d, rf"$\|\tilde\theta\|$, {style(name).label}")
        np.testing.assert_allclose(norm, np.linalg.norm(r.q_des - r.q, axis=1), rtol=1e-14)
        assert norm[0] == pytest.approx(0.2 * np.sqrt(3))  # start offset Δ = 0.2 rad on every joint
    # Section 4: after about 1 s the GVC error norm is distinctly smaller
    _, gvc = line(d, rf"$\|\tilde\theta\|$, {GVC}")
    _, cl = line(d, rf"$\|\tilde\theta\|$, {CL}")
    assert np.all(gvc[300:] < cl[300:])


def test_figure3_quasi_velocities_and_N_follow_the_papers_ordering(paper, figs):
    robot, results = paper
    gvc = results["gvc"]
    _, tau, c, d = figs["figure3"].axes
    _, u3 = line(c, "$u_{3}$")
    _, v3 = line(c, r"$\dot\theta_{3}$")
    np.testing.assert_allclose(u3, v3, rtol=0, atol=1e-12)  # Υ unit upper: u_N = θ̇_N
    _, u1 = line(c, "$u_{1}$")
    data = robot.model.createData()
    N = np.column_stack([line(d, f"$N_{{{k + 1}}}$")[1] for k in range(3)])
    for i in (0, 100, 200, 400, 600):
        M = pin.crba(robot.model, data, gvc.q[i])
        v = gvc.v[i]  # u_1 carries the couplings: u_1 = θ̇_1 + (M_12 θ̇_2 + M_13 θ̇_3) / M_11
        assert u1[i] == pytest.approx(v[0] + (M[0, 1] * v[1] + M[0, 2] * v[2]) / M[0, 0], rel=1e-10, abs=1e-12)
        assert N[i, 0] == pytest.approx(M[0, 0], rel=1e-12)  # N_1 = M_11
        assert np.prod(N[i]) == pytest.approx(np.linalg.det(M), rel=1e-10)  # det M = ∏ N_k
    # torques: GVC solid, CL dashed and thinner, both runs' data
    lines = data_lines(tau)
    solid = [ln for ln in lines if ln.get_linestyle() == "-"]
    dashed = [ln for ln in lines if ln.get_linestyle() == "--"]
    assert len(solid) == len(dashed) == 3
    assert all(s.get_linewidth() > d.get_linewidth() for s, d in zip(solid, dashed, strict=True))
    np.testing.assert_array_equal(np.column_stack([ln.get_ydata() for ln in dashed]), results["classical"].tau)


def test_figure4_norm_phase_curves_and_energies(paper, figs):
    robot, results = paper
    gvc, cl = results["gvc"], results["classical"]
    a, b, c, d = figs["figure4"].axes
    _, norm = line(a, r"$\|\Upsilon^{-1}\|_2$")
    assert np.all(norm > 1.0)  # Section 4: the norm is bigger than 1 all the time
    assert list(line(a, "1")[1]) == [1.0, 1.0]

    for k in range(3):  # phase curves: GVC u_k solid, CL v_k dashed, against θ̃_k of each run
        x, y = line(b, f"$u_{{{k + 1}}}$")
        np.testing.assert_allclose(x, gvc.q_des[:, k] - gvc.q[:, k], atol=1e-15)
        np.testing.assert_array_equal(y, gvc.u[:, k])
        x, y = line(b, f"$v_{{{k + 1}}}$")
        np.testing.assert_allclose(x, cl.q_des[:, k] - cl.q[:, k], atol=1e-15)
        np.testing.assert_array_equal(y, cl.v[:, k])
    styles = {ln.get_label()[1]: ln.get_linestyle() for ln in data_lines(b)}
    assert styles == {"u": "-", "v": "--"}

    parts = [line(c, rf"$\frac{{1}}{{2}}N_{{{k + 1}}}u_{{{k + 1}}}^2$")[1] for k in range(3)]
    _, total = line(c, "$K$")
    np.testing.assert_allclose(np.sum(parts, axis=0), total, rtol=1e-12)
    data = robot.model.createData()
    for i in (50, 80, 120, 300):  # eq. (7): ½ Σ N_k u_k² = ½ θ̇ᵀ M θ̇
        M = pin.crba(robot.model, data, gvc.q[i])
        assert total[i] == pytest.approx(0.5 * gvc.v[i] @ M @ gvc.v[i], rel=1e-10)

    _, k_gvc = line(d, f"$K$, {GVC}")
    _, k_cl = line(d, f"$K$, {CL}")
    assert np.isnan(k_gvc[0])  # K(0) = 0 is not drawn on the log axis
    assert np.all(k_gvc[300:] < k_cl[300:])  # Section 4: after t_f GVC reduces K faster


def test_one_controller_draws_what_exists_and_notes_the_rest(paper):
    _, results = paper
    gvc, cl = results["gvc"], results["classical"]
    only_gvc = [plots.figure2(gvc, None, t_f=1.0), plots.figure3(gvc, None, t_f=1.0), plots.figure4(gvc, None, t_f=1.0)]
    assert all(len(f.axes) == 4 for f in only_gvc)
    c = only_gvc[0].axes[2]
    assert data_lines(c) == [] and any(t.get_gid() == "missing" for t in c.texts)
    assert len(data_lines(only_gvc[0].axes[3])) == 1
    fig3, fig4 = plots.figure3(None, cl, t_f=1.0), plots.figure4(None, cl, t_f=1.0)
    assert [len(data_lines(ax)) for ax in fig3.axes] == [1, 3, 0, 0]
    assert [len(data_lines(ax)) for ax in fig4.axes] == [0, 3, 0, 1]
    # without both of the paper's controllers, figures() draws the comparison only
    for name in results:
        figs = plots.figures({name: results[name]}, t_f=1.0)
        assert list(figs) == ["comparison", "taskspace"]  # a run of scenario.run has its frame's positions
        assert [len(data_lines(ax)) for ax in figs["comparison"].axes] == [1, 1, 1, 1]
    with pytest.raises(ValueError, match="no results to plot"):
        plots.figures({})


def test_t_f_is_inferred_from_the_desired_velocity(paper):
    assert plots.infer_t_f(paper[1]["gvc"]) == pytest.approx(1.0)


def test_save_figures_writes_the_papers_figures_and_the_comparison(paper, tmp_path):
    paths = plots.save_figures(paper[1], tmp_path, "png", t_f=1.0)
    names = ("figure2", "figure3", "figure4", "comparison", "taskspace")
    assert [p.name for p in paths] == [f"{name}.png" for name in names]
    for p in paths:
        head = p.read_bytes()[:24]
        assert head.startswith(b"\x89PNG")
        width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")  # IHDR, big-endian
        assert width >= 1200 and height >= 900


@pytest.mark.parametrize(("fmt", "magic"), [("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_save_figures_writes_vector_formats(paper, tmp_path, fmt, magic):
    """Which figures are written does not depend on the format (above); each format's file is one:
    the comparison alone (a run without the paper's pair) is enough to show it."""
    (path,) = plots.save_figures({"gvc": paper[1]["gvc"]}, tmp_path, fmt, t_f=1.0, names=("comparison",))
    assert path.name == f"comparison.{fmt}" and path.read_bytes().startswith(magic)


def test_unknown_format_is_refused(paper, tmp_path):
    with pytest.raises(ValueError, match="png, pdf, svg"):
        plots.save_figures(paper[1], tmp_path, "gif")


CHAIN = """<robot name="chain5">
  <link name="base"/>
{links}
</robot>"""
LINK = """  <joint name="j{k}" type="revolute">
    <parent link="{parent}"/><child link="l{k}"/>
    <origin xyz="0 0 {z}"/><axis xyz="{axis}"/>
    <limit lower="-3" upper="3" effort="200" velocity="10"/>
  </joint>
  <link name="l{k}">
    <inertial><origin xyz="0.1 0 0.15"/><mass value="{m}"/>
      <inertia ixx="0.3" iyy="0.3" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>"""


def test_any_number_of_joints(tmp_path):
    links = "\n".join(
        LINK.format(
            k=k,
            parent="base" if k == 1 else f"l{k - 1}",
            z=0.0 if k == 1 else 0.3,
            axis="0 0 1" if k % 2 else "0 1 0",
            m=3.0 - 0.4 * k,
        )
        for k in range(1, 6)
    )
    urdf = tmp_path / "chain5.urdf"
    urdf.write_text(CHAIN.format(links=links))
    robot = load_robot(urdf)
    scenario = default_scenario(robot).with_(duration=0.5)
    results = run(robot, scenario)
    figs = plots.figures(results, t_f=scenario.t_f)
    n = 5
    assert [len(data_lines(ax)) for ax in figs["figure2"].axes] == [2 * n, n, n, 2]
    assert [len(data_lines(ax)) for ax in figs["figure3"].axes] == [2, 2 * n, 2 * n, n]
    assert [len(data_lines(ax)) for ax in figs["figure4"].axes] == [1, 2 * n, n + 1, 2]
    assert all(len(ln.get_xdata()) == 101 for f in figs.values() for ax in f.axes for ln in data_lines(ax))


def test_a_run_shorter_than_the_motion_marks_no_t_f(paper):
    robot, _ = paper
    short = run(robot, paper_scenario().with_(duration=0.4), ("gvc",))
    assert plots.infer_t_f(short["gvc"]) is None
    for fig in plots.figures(short, t_f=1.0).values():
        for ax in fig.axes:
            assert not [ln for ln in ax.get_lines() if ln.get_gid() == "t_f"]
            if ax.get_xlabel().startswith("time") and ax.get_lines():
                assert ax.get_xlim()[1] < 0.5  # the axis is not stretched to t_f = 1 s


# --- synthetic results: arrays made here, so every drawn value is known ----------------------


def synthetic(controller, n, steps=601, duration=3.0, scale=0.2, params=None, torque=10.0):
    """A result of n joints: desired motion sin(πt)/(k+1) for 1 s then rest, error scale·e^{-t}·(−1)^k·(k+1)/n,
    torques [3a, 4a, ...] with a = torque·sin 3t (‖τ‖ = 5|a| for n = 2), GVC-like u, N, ‖Υ⁻¹‖."""
    t = np.linspace(0.0, duration, steps)
    k = np.arange(1, n + 1)
    v_des = np.where(t[:, None] < 1.0, np.cos(np.pi * t)[:, None] * np.pi / k, 0.0)
    q_des = np.where(t[:, None] < 1.0, np.sin(np.pi * t)[:, None] / k, 0.0)
    e = scale * np.exp(-t)[:, None] * (-1.0) ** k * k / n
    v = v_des + np.gradient(-e, t, axis=0)
    tau = torque * np.sin(3 * t)[:, None] * np.resize([3.0, 4.0], n)
    N = 1.0 + 0.1 * k + 0.05 * np.cos(t)[:, None]
    result = SimulationResult(
        controller=controller,
        t=t,
        q=q_des - e,
        v=v,
        q_des=q_des,
        v_des=v_des,
        tau=tau,
        e=e,
        e_norm=np.linalg.norm(e, axis=1),
        ev_norm=np.linalg.norm(v_des - v, axis=1),
        kinetic_energy=0.5 * np.sum(N * v**2, axis=1),
        recorded={
            "u": Recorded("u", "rad/s", "quasi-velocities", v),
            "N": Recorded("N", "kg m^2", "diagonal of N", N),
            "yinv_norm": Recorded("yinv_norm", "-", "‖Υ⁻¹‖₂", 1.2 + 0.1 * np.sin(t)),
            "quasi_kinetic_energy": Recorded("quasi_kinetic_energy", "J", "½ N_k u_k²", 0.5 * N * v**2),
        },
        params=params or {},
        dt=float(t[1] - t[0]),
    )
    return result


def pair(n, scale_gvc, scale_cl, **kw):
    return {
        "classical": synthetic("classical", n, scale=scale_cl, **kw),
        "gvc": synthetic("gvc", n, scale=scale_gvc, **kw),
    }


def rendered(fig):
    fig.canvas.draw()  # runs the layout engine and places every text
    return fig.canvas.get_renderer()


def drawn_points(fig):
    """Display coordinates of every data point drawn in the figure."""
    points = [ln.get_transform().transform(ln.get_xydata()) for ax in fig.axes for ln in data_lines(ax)]
    points = np.concatenate([p for p in points if len(p)])
    return points[np.all(np.isfinite(points), axis=1)]


def inside(box, points):
    return (box.x0 < points[:, 0]) & (points[:, 0] < box.x1) & (box.y0 < points[:, 1]) & (points[:, 1] < box.y1)


# --- decimation ---------------------------------------------------------------------------------


def test_decimate_keeps_the_peaks_in_time_order_within_the_bound():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 30.0, 147_001)
    y = np.cumsum(rng.normal(size=t.size)) + 50.0 * (np.arange(t.size) == 123_457)  # a one-sample spike
    y[1000:1010] = np.nan
    td, yd = plots.decimate(t, y, 4000)
    assert 1000 < len(td) <= 4000
    assert np.all(np.diff(td) > 0)  # time order, no duplicates
    assert td[0] == t[0] and td[-1] == t[-1] and yd[0] == y[0] and yd[-1] == y[-1]
    assert np.nanmax(yd) == np.nanmax(y) and np.nanmin(yd) == np.nanmin(y)
    assert t[123_457] in td
    rows = np.searchsorted(t, td)  # every kept sample is one of the series, unchanged
    np.testing.assert_array_equal(t[rows], td)
    np.testing.assert_array_equal(y[rows], yd)


def test_decimate_leaves_a_short_series_alone_and_bounds_several_columns():
    t = np.linspace(0, 1, 601)
    y = np.sin(7 * t)
    td, yd = plots.decimate(t, y, 4000)
    np.testing.assert_array_equal(td, t)
    np.testing.assert_array_equal(yd, y)
    t = np.linspace(0, 1, 50_000)
    xy = np.column_stack([np.sin(40 * t), np.cos(31 * t) + (t == t[777])])
    td, xyd = plots.decimate(t, xy, 600)
    assert len(td) <= 600 and xyd.shape == (len(td), 2)
    np.testing.assert_array_equal(xyd.max(axis=0), xy.max(axis=0))
    np.testing.assert_array_equal(xyd.min(axis=0), xy.min(axis=0))
    with pytest.raises(ValueError, match="max_points"):
        plots.decimate(t, xy, 5)


def test_decimate_path_keeps_a_short_loop_of_a_long_run():
    n = 200_000  # one circle in the first 2000 steps, then rest at its start
    phi = np.minimum(np.arange(n) / 2000, 1.0) * 2 * np.pi
    x, y = np.cos(phi), np.sin(phi)
    rows = plots.decimate_path(x, y, 4000)
    assert len(rows) <= 4000 and rows[0] == 0 and rows[-1] == n - 1 and np.all(np.diff(rows) > 0)
    length = np.sum(np.hypot(np.diff(x[rows]), np.diff(y[rows])))
    assert length == pytest.approx(2 * np.pi, rel=1e-5)  # the polyline of kept points is the circle
    _, xy = plots.decimate(np.arange(n), np.column_stack([x, y]), 4000)  # time buckets lose it
    assert np.sum(np.hypot(*np.diff(xy, axis=0).T)) < 0.99 * 2 * np.pi
    np.testing.assert_array_equal(plots.decimate_path(x[:100], y[:100]), np.arange(100))


def test_a_long_run_is_drawn_from_a_few_thousand_points_with_its_peaks():
    results = pair(3, 0.3, 0.2, steps=147_001, duration=30.0)
    for name, r in results.items():  # a one-step spike in the torque and the error of joint 2
        tau, e = r.tau.copy(), r.e.copy()
        tau[99_999, 1] = 1e3
        e[88_888, 1] = 0.9
        results[name] = dataclasses.replace(r, tau=tau, tau_cmd=None, e=e)
    figs = plots.figures(results, t_f=1.0)
    for name, fig in figs.items():
        for ax in fig.axes:
            for ln in data_lines(ax):
                assert len(ln.get_xdata()) <= plots.MAX_POINTS, (name, ax.get_title())
    _, tau, _, _ = figs["figure3"].axes
    assert max(np.max(ln.get_ydata()) for ln in data_lines(tau)) == 1e3
    for ax in figs["figure2"].axes[1:3]:
        assert max(np.max(ln.get_ydata()) for ln in data_lines(ax)) == 0.9
    (norm,) = [ln for ln in data_lines(figs["comparison"].axes[3]) if ln.get_label() == GVC]
    assert np.max(norm.get_ydata()) == np.sqrt(1e6 + np.sum(results["gvc"].tau[99_999, [0, 2]] ** 2))


# --- figures that tell the truth ----------------------------------------------------------------


@pytest.mark.parametrize(("scale_gvc", "scale_cl"), [(0.5, 0.1), (0.1, 0.5)])
def test_figure2_b_and_c_share_a_range_that_holds_both_controllers(scale_gvc, scale_cl):
    results = pair(4, scale_gvc, scale_cl)
    fig = plots.figures(results)["figure2"]
    rendered(fig)
    low = min(r.e.min() for r in results.values())
    high = max(r.e.max() for r in results.values())
    for ax in fig.axes[1:3]:
        y0, y1 = ax.get_ylim()
        assert y0 <= low and high <= y1
        assert y1 - y0 < 1.3 * (high - low)  # not stretched beyond the usual margins
    assert fig.axes[1].get_ylim() == fig.axes[2].get_ylim()


def test_figure2_range_holds_the_gvc_errors_of_a_stock_arm():
    robot = load_robot("ur5")  # its GVC errors reach further than the classical ones
    results = run(robot, default_scenario(robot).with_(duration=0.5))
    assert results["gvc"].e.min() < results["classical"].e.min()
    fig = plots.figures(results)["figure2"]
    rendered(fig)
    for ax in fig.axes[1:3]:
        y0, y1 = ax.get_ylim()
        assert y0 <= min(r.e.min() for r in results.values()) and max(r.e.max() for r in results.values()) <= y1


def many_joint_figures(n=14):
    conditions = "payload 5 kg at tool, |τ| ≤ 300 N m, noise 1e-3/1e-2, " + "a long note " * 6
    # errors of a few mrad and torques of kN have long tick labels (they pushed the 2(c) label out)
    results = pair(n, 3e-3, 2e-3, params={"torque_limit": [3000.0] * n}, torque=300.0)
    return plots.figures(results, label="a robot with a long name", conditions=conditions)


def placed(figures: dict) -> dict:
    """The figures as :func:`gvc_pin.plots.save_figures` writes them: laid out by plots.place."""
    for name, fig in figures.items():
        assert plots.place(fig), name
    return figures


@pytest.fixture(scope="module")
def many(paper):
    return {
        "paper": None,
        "14 joints": many_joint_figures(),
        "paper, placed": placed(plots.figures(paper[1], t_f=1.0)),
        "14 joints, placed": placed(many_joint_figures()),
    }


@pytest.mark.parametrize("which", ["paper", "14 joints", "paper, placed", "14 joints, placed"])
def test_legends_cover_no_data_and_every_text_is_inside_the_figure(figs, many, which):
    for name, fig in (figs if which == "paper" else many[which]).items():
        renderer = rendered(fig)
        points = drawn_points(fig)
        frame = fig.bbox
        for ax in fig.axes:
            legend = ax.get_legend()
            box = legend.get_window_extent(renderer)
            assert not inside(box, points).any(), (name, ax.get_title())
            for other in fig.axes:
                assert not box.overlaps(other.bbox), (name, ax.get_title(), other.get_title())
        tight = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)  # every drawn artist, in pixels
        assert frame.x0 <= tight.x0 and tight.x1 <= frame.x1 and frame.y0 <= tight.y0 and tight.y1 <= frame.y1, name
        boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]  # panels with labels and legends apart
        title = fig._suptitle.get_window_extent(renderer)
        assert not any(title.overlaps(box) for box in boxes), name
        for i, first in enumerate(boxes):
            for second in boxes[i + 1 :]:
                assert not first.overlaps(second), name


def test_fourteen_joints_have_fourteen_colours_kept_in_every_panel(many):
    fig2, fig3 = many["14 joints"]["figure2"], many["14 joints"]["figure3"]
    colours = [ln.get_color() for ln in data_lines(fig2.axes[1])]
    assert len(colours) == 14 and len(set(colours)) == 14
    assert [ln.get_color() for ln in data_lines(fig3.axes[3])] == colours  # N_k in the colour of θ̃_k
    for n in (3, 10, 20, 39):
        assert len(set(plots.joint_colors(n))) == n


def test_titles_name_the_conditions_given_or_recorded():
    results = pair(2, 0.2, 0.1, params={"conditions": "payload 5 kg at tool"})
    for fig in plots.figures(results, label="arm").values():
        title = fig.get_suptitle().replace("\u00a0", " ")  # a quantity's spaces are no-break spaces
        assert "(arm)" in title and "payload 5 kg at tool" in title
    figs = plots.figures(results, conditions="noise 1e-3/1e-2")
    assert all("noise 1e-3/1e-2" in f.get_suptitle() and "payload" not in f.get_suptitle() for f in figs.values())
    assert all(
        ":" in f.get_suptitle() and "—" not in f.get_suptitle() for f in plots.figures(pair(2, 0.2, 0.1)).values()
    )


def test_torque_panels_show_the_limits():
    limits = [30.0, 45.0]
    results = pair(2, 0.2, 0.1, params={"torque_limit": limits})
    figs = plots.figures(results)
    tau = figs["figure3"].axes[1]
    marks = [ln for ln in tau.get_lines() if ln.get_gid() == "limit"]
    assert sorted(ln.get_ydata()[0] for ln in marks) == [-45.0, -30.0, 30.0, 45.0]
    joint = {ln.get_label(): ln.get_color() for ln in data_lines(tau)}
    for ln in marks:  # each limit in its joint's colour
        k = limits.index(abs(ln.get_ydata()[0])) + 1
        assert ln.get_color() == joint[f"$\\tau_{{{k}}}$"]
    (norm_limit,) = [ln for ln in figs["comparison"].axes[3].get_lines() if ln.get_gid() == "limit"]
    assert norm_limit.get_ydata()[0] == pytest.approx(np.hypot(30.0, 45.0))
    assert tau.get_ylim()[0] <= -45.0 and tau.get_ylim()[1] >= 45.0
    half = pair(2, 0.2, 0.1, params={"torque_limit": [30.0, None]})  # joint 2 unlimited
    unlimited_2 = plots.figure3(half["gvc"], half["classical"]).axes[1]
    assert [ln.get_ydata()[0] for ln in unlimited_2.get_lines() if ln.get_gid() == "limit"] == [30.0, -30.0]
    with pytest.raises(ValueError, match="torque_limit has 3 values for 2 joints"):
        plots.figures(pair(2, 0.2, 0.1, params={"torque_limit": [1.0, 2.0, 3.0]}))
    plain = plots.figures(pair(2, 0.2, 0.1))
    assert not [ln for f in plain.values() for ax in f.axes for ln in ax.get_lines() if ln.get_gid() == "limit"]


def test_comparison_draws_every_controller_in_its_style():
    names = ("gvc", "classical", "pd_extra")
    results = {name: synthetic(name, 2, scale=0.1 * (i + 1)) for i, name in enumerate(names)}
    figs = plots.figures(results)
    assert list(figs) == ["figure2", "figure3", "figure4", "comparison"]
    fig = figs["comparison"]
    for ax in fig.axes:
        lines = data_lines(ax)
        assert [ln.get_label() for ln in lines] == [style(name, i).label for i, name in enumerate(names)]
        assert [ln.get_color() for ln in lines] == [style(name, i).color for i, name in enumerate(names)]
        assert len({str(ln.get_linestyle()) for ln in lines}) == 3  # coinciding curves stay apart
    a, d = fig.axes[0], fig.axes[3]
    for ln, r in zip(data_lines(a), results.values(), strict=True):
        np.testing.assert_allclose(ln.get_ydata(), np.sqrt(np.sum(r.e**2, axis=1)))
    for ln in data_lines(d):  # τ = a·[3, 4]: ‖τ‖ = 5|a|
        np.testing.assert_allclose(ln.get_ydata(), 50.0 * np.abs(np.sin(3 * ln.get_xdata())), atol=1e-12)
    # the paper's figures take the paper's pair, whatever else was run: GVC's errors in 2(b)
    np.testing.assert_array_equal(data_lines(figs["figure2"].axes[1])[0].get_ydata(), results["gvc"].e[:, 0])
    np.testing.assert_array_equal(data_lines(figs["figure2"].axes[2])[0].get_ydata(), results["classical"].e[:, 0])
    assert list(plots.figures({"pd_extra": results["pd_extra"]})) == ["comparison"]


def test_a_log_axis_within_one_decade_still_has_labelled_ticks(paper):
    """A short run spans less than a decade in ‖θ̃‖: its log axis must still say where it is."""
    robot, _ = paper
    short = run(robot, paper_scenario().with_(duration=0.2))
    fig = plots.figures(short)["comparison"]
    fig.canvas.draw()
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert hi / lo < 10
    labels = [t.get_text() for t in ax.get_yticklabels(minor=True) + ax.get_yticklabels() if t.get_visible()]
    assert len([t for t in labels if t]) >= 2, labels


# --- the command's figure process ---------------------------------------------------------------


def test_the_command_never_imports_matplotlib_and_its_figure_process_draws_every_figure(tmp_path):
    """gvc-sim forks the figure process before the run (gvc_pin.figure_workers.prestart): the
    command's own interpreter never imports matplotlib, and every figure is written."""
    import subprocess
    import sys

    code = (
        "import sys; from gvc_pin.cli import main; code = main(sys.argv[1:]); "
        "print('matplotlib' in sys.modules); sys.exit(code)"
    )
    argv = [sys.executable, "-c", code, str(URDF), "--duration", "0.2", "--out", str(tmp_path), "-q"]
    out = subprocess.run(argv, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False"]
    written = sorted(p.name for p in tmp_path.glob("*.png"))
    assert written == sorted(f"{name}.png" for name in ("figure2", "figure3", "figure4", "comparison", "taskspace"))


def test_a_run_that_fails_leaves_no_figure_process(tmp_path, capsys):
    import multiprocessing

    from gvc_pin.cli import main

    assert main([str(tmp_path / "missing.urdf"), "--out", str(tmp_path / "out"), "-q"]) == 2  # after the fork
    assert "no such file" in capsys.readouterr().err
    assert not multiprocessing.active_children()
    assert not list(tmp_path.glob("*.png"))


# --- blanks and workers -------------------------------------------------------------------------


def _plain_figure():
    """A 2x2 figure made here as matplotlib makes one, no tick made in advance."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    fig = Figure(figsize=plots.FIGSIZE, dpi=plots.DPI, layout=ConstrainedLayoutEngine())
    FigureCanvasAgg(fig)
    fig.subplots(2, 2)
    return fig


def test_a_figure_drawn_into_a_blank_is_the_figure_drawn_from_nothing(paper, tmp_path):
    """plots.blank makes ticks beforehand: the pixels are those of a figure whose ticks matplotlib
    made while drawing (every figure of the paper run, its task-space figure included)."""
    results = paper[1]
    names = plots.figure_names(results)
    made = plots.save_figures(results, tmp_path / "blank", t_f=1.0, blanks=[plots.blank() for _ in names])
    plain = plots.save_figures(results, tmp_path / "plain", t_f=1.0, blanks=[_plain_figure() for _ in names])
    assert [p.name for p in made] == [f"{name}.png" for name in names]
    for a, b in zip(made, plain, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_place_puts_each_title_where_matplotlib_puts_it_above_an_offset_text():
    """plots.place places the titles itself (matplotlib measures the y axis again for it): at
    the panel's top, or lifted above the y axis's offset text ("1e-5") it would overlap,
    exactly where matplotlib's own placement puts them when asked again after the layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=plots.FIGSIZE, dpi=plots.DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2).ravel()
    t = np.linspace(0.0, 1.0, 50)
    for k, ax in enumerate(axes):
        ax.plot(t, 1.0 + 1e-5 * t if k % 2 else t)  # odd panels: an offset text at the top left
        ax.set_title("a long title of a panel that reaches over its whole width, as the figures' titles do")
    assert plots.place(fig)
    fig.canvas.draw()
    placed = [ax.title.get_position()[1] for ax in axes]
    renderer = fig.canvas.get_renderer()
    assert [bool(ax.yaxis.offsetText.get_text()) for ax in axes] == [False, True, False, True]
    for ax in axes:
        ax._autotitlepos = True
        ax._update_title_position(renderer)  # matplotlib's own placement, from the laid-out figure
    assert [ax.title.get_position()[1] for ax in axes] == pytest.approx(placed, abs=1e-9)
    assert placed[0] == placed[2] == 1.0 and placed[1] > 1.0 and placed[3] > 1.0
    for ax in axes[1::2]:  # lifted clear of the offset text, and the layout kept room for it
        assert ax.title.get_window_extent(renderer).y0 >= ax.yaxis.offsetText.get_window_extent(renderer).y1 - 1e-6
        assert ax.title.get_window_extent(renderer).y1 <= fig.bbox.y1


def test_a_grid_place_cannot_lay_out_leaves_its_titles_to_matplotlib():
    """When the texts leave the panels no room, place changes nothing: the titles it held while
    measuring are placed by matplotlib again (lifted above an offset text when drawn)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5), dpi=plots.DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2).ravel()
    for ax in axes:
        ax.plot([0.0, 1.0], [1.0, 1.0 + 1e-5])
        ax.set_title("a title far too long for so small a panel")
        ax.set_ylabel("a label far too long for so small a panel as this one")
    assert not plots.place(fig)
    fig.canvas.draw()
    assert all(ax.yaxis.offsetText.get_text() for ax in axes)
    assert all(ax.title.get_position()[1] > 1.0 for ax in axes)  # matplotlib lifted them again


def test_typeset_ahead_leaves_a_figure_nothing_of_its_run_to_typeset(paper, tmp_path, monkeypatch):
    """A blank whose renderer typeset the figures' titles and labels ahead (what the figure
    process does while the run is simulated) draws each figure of the paper run without typesetting
    any of the mathtext titles and axis labels the drawn figure shows; told the run's joints and
    controllers as well, and keeping enough formulas, without typesetting any formula at all; and
    to the same pixels as a figure drawn from nothing. Without it, those formulas are typeset
    while drawing."""
    from matplotlib import _mathtext
    from matplotlib.cbook import is_math_text
    from matplotlib.mathtext import MathTextParser

    monkeypatch.setattr(MathTextParser, "_parse_cached", MathTextParser._parse_cached)  # restored afterwards
    plots.keep_formulas()
    parsed: list[str] = []
    parse = _mathtext.Parser.parse  # matplotlib parses a formula only when its renderer has not yet
    monkeypatch.setattr(_mathtext.Parser, "parse", lambda self, s, *a, **k: parsed.append(s) or parse(self, s, *a, **k))
    results = paper[1]
    run = {"joints": results["gvc"].v.shape[1], "controllers": list(results)}
    for name in plots.figure_names(results):
        fig = plots.figures(results, t_f=1.0, names=(name,))[name]
        shown = {t for ax in fig.axes for t in (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) if is_math_text(t)}
        legends = {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()}
        assert shown, name
        for ahead in ("nothing", "panels", "run"):
            blank = plots.blank()
            if ahead != "nothing":
                assert plots.typeset_ahead(blank, **(run if ahead == "run" else {})) > 0
            parsed.clear()
            (path,) = plots.save_figures(results, tmp_path / ahead, t_f=1.0, names=(name,), blanks=[blank])
            if ahead == "nothing":  # the check can fail: drawn from nothing, the figure typesets them itself
                assert shown | {t for t in legends if is_math_text(t)} <= set(parsed), name
            elif ahead == "panels":
                assert not shown & set(parsed), name
            else:
                assert parsed == [], name
                assert path.read_bytes() == (tmp_path / "nothing" / path.name).read_bytes(), name


def test_legend_texts_are_the_entries_of_the_legends_drawn(paper):
    """What typeset_ahead is told of a run holds every legend entry its figures show (entries it
    did not know would be typeset by the workers: slower, never wrong)."""
    results = paper[1]
    expected = plots.legend_texts(results["gvc"].v.shape[1], list(results))
    drawn = {
        t.get_text()
        for fig in plots.figures(results, t_f=1.0).values()
        for ax in fig.axes
        if ax.get_legend()
        for t in ax.get_legend().get_texts()
    }
    assert drawn and drawn <= expected
    assert {r"$\tilde\theta_{3}$", r"$\|\tilde\theta\|$, GVC (eq. 10)", "CL (eq. 8)"} <= drawn


def test_a_figure_is_drawn_only_into_an_empty_figure(paper):
    used = plots.figure2(paper[1]["gvc"], paper[1]["classical"], t_f=1.0)
    with pytest.raises(ValueError, match=r"empty figure of plots\.blank"):
        plots.figure3(paper[1]["gvc"], paper[1]["classical"], fig=used)


def test_the_figure_process_told_the_run_ahead_draws_the_figures_drawn_here(paper, tmp_path):
    """The process of prestart, told the run's joints and controllers (expect) before the results,
    typesets their legends while it waits; the figures it draws are byte for byte those drawn
    here from nothing."""
    from gvc_pin.figure_workers import can_fork, discard, expect, prestart, start_figures

    if not can_fork():
        pytest.skip("the figure process is forked")
    results = paper[1]
    prestart()
    try:
        expect(results["gvc"].v.shape[1], list(results))
        written = start_figures(results, tmp_path / "server", t_f=1.0).result()
    finally:
        discard()
    here = plots.save_figures(results, tmp_path / "here", t_f=1.0)
    assert [p.name for p in written] == [p.name for p in here]
    for a, b in zip(written, here, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_a_figure_process_that_stopped_is_named_when_its_figures_are_asked_for():
    from gvc_pin.figure_workers import can_fork, discard, expect, prestart

    if not can_fork():
        pytest.skip("the figure process is forked")
    server = prestart()
    assert server is not None
    try:
        server._process.kill()
        server._process.join()
        expect(3, ["gvc", "classical"])  # a broken pipe: drawing the figures says so, not this
        server.submit(({}, Path("unused"), "png", {}))
        with pytest.raises(RuntimeError, match="stopped without drawing the figures"):
            server.result()
    finally:
        discard()


def test_figures_drawn_by_forked_workers_are_those_drawn_here(paper, tmp_path):
    """start_figures forks one worker per figure (nothing pickled: each inherits the results and
    its own copy of the one blank); what they write is byte for byte what this process writes
    into new figures."""
    from gvc_pin.figure_workers import can_fork, start_figures

    results = paper[1]
    names = plots.figure_names(results)
    pending = start_figures(results, tmp_path / "w", prestarted=False, blank=plots.blank(), t_f=1.0)
    written = pending.result()
    here = plots.save_figures(results, tmp_path / "here", t_f=1.0)
    assert [p.name for p in written] == [p.name for p in here] == [f"{n}.png" for n in names]
    for a, b in zip(written, here, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    if can_fork():
        import multiprocessing

        assert not multiprocessing.active_children()


def test_a_worker_that_fails_raises_its_error_here_and_cancel_stops_the_others(tmp_path):
    import multiprocessing
    import time

    from gvc_pin.figure_workers import can_fork, start_in_workers

    if not can_fork():
        pytest.skip("workers are forked only where processes can be forked")

    def job(seconds, fail):
        time.sleep(seconds)
        if fail:
            raise RuntimeError("the renderer ran out of memory")
        return seconds

    assert start_in_workers(job, [(0.0, False), (0.01, False), (0.02, False)], 2).result() == [0.0, 0.01, 0.02]
    with pytest.raises(RuntimeError, match="ran out of memory"):
        start_in_workers(job, [(0.0, True), (0.0, False)], 2).result()
    assert not multiprocessing.active_children()
    pending = start_in_workers(job, [(60.0, False), (60.0, False)], 2)
    started = time.monotonic()
    pending.cancel()
    assert time.monotonic() - started < 30 and not multiprocessing.active_children()


def _pixels(fig) -> np.ndarray:
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def _counting_ticks(monkeypatch) -> dict:
    """Count the calls of matplotlib's own ``Axis._update_ticks``, per axis."""
    from matplotlib.axis import Axis

    calls: dict = {}
    own = Axis._update_ticks

    def counted(self):
        calls[self] = calls.get(self, 0) + 1
        return own(self)

    monkeypatch.setattr(Axis, "_update_ticks", counted)
    return calls


@pytest.mark.parametrize("name", ["figure2", "figure3", "figure4", "comparison", "taskspace"])
def test_ticks_worked_out_once_a_draw_are_the_pixels_matplotlib_draws(paper, monkeypatch, name):
    """plots._ticks_once: drawn with each axis's ticks worked out once, every figure of the paper
    run (the task-space figure's equal aspect included) has the pixels of matplotlib's own draw,
    which works them out at least twice an axis."""
    calls = _counting_ticks(monkeypatch)
    drawn = []
    for once in (False, True):
        (fig,) = plots.figures(paper[1], t_f=1.0, names=(name,)).values()
        assert plots.place(fig)
        calls.clear()
        if once:
            with plots._ticks_once(fig):
                fig.canvas.draw()
        else:
            fig.canvas.draw()
        axes = [axis for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)]
        drawn.append((_pixels(fig), [calls.get(axis, 0) for axis in axes]))
    (plain, plain_calls), (once, once_calls) = drawn
    assert np.array_equal(plain, once)
    assert min(plain_calls) >= 2  # matplotlib's own: for the ticks and again for the label's place
    assert once_calls == [1] * len(once_calls)


def test_ticks_once_works_the_ticks_out_again_when_the_limits_or_the_panel_move():
    """Within plots._ticks_once an axis's ticks are those of its limits and its panel's place
    at the time: moved limits, or a panel moved or resized (as plots.place does), give the
    ticks and label extents matplotlib gives them without it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0, 3.0), dpi=plots.DPI)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    renderer = fig.canvas.get_renderer()
    start = (tuple(ax.get_ylim()), tuple(ax.get_position().bounds))
    states = [start, ((0.0, 1000.0), start[1]), ((0.0, 1000.0), (0.5, 0.5, 0.4, 0.1))]

    def seen(limits, place):
        ax.set_ylim(*limits)
        ax.set_position(place)
        ticks = ax.yaxis._update_ticks()
        boxes, _ = ax.yaxis._get_ticklabel_bboxes(ticks, renderer)
        return [t.get_loc() for t in ticks], [b.bounds for b in boxes]

    with plots._ticks_once(fig):
        once = [seen(*state) for state in states]
    own = [seen(*state) for state in states]
    assert once == own
    assert once[0][0] != once[1][0] != once[2][0]  # each move changed the ticks


def test_ticks_once_within_another_draws_the_same_and_leaves_matplotlibs_own_methods(paper):
    """A _ticks_once within another (plots.place inside a caller's) leaves the axes to the outer
    one: the pixels are those of place and a draw each in its own, and when it ends every axis
    has matplotlib's own methods again."""
    drawn = []
    for nested in (False, True):
        (fig,) = plots.figures(paper[1], t_f=1.0, names=("figure2",)).values()
        if nested:  # plots.place works within its own _ticks_once
            with plots._ticks_once(fig):
                plots.place(fig)
                fig.canvas.draw()
        else:
            plots.place(fig)
            with plots._ticks_once(fig):
                fig.canvas.draw()
        drawn.append(_pixels(fig))
        axes = [axis for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)]
        assert not any({"_update_ticks", "_get_ticklabel_bboxes"} & set(vars(axis)) for axis in axes)
    assert np.array_equal(*drawn)


@pytest.mark.parametrize("transparent", [False, True])
def test_write_png_writes_the_pixels_of_savefig_without_the_alpha_of_an_opaque_figure(paper, tmp_path, transparent):
    """plots.write_png writes what matplotlib's savefig writes, with its resolution: an opaque
    figure (every figure here) as RGB, one that is not as RGBA."""
    from PIL import Image

    paths = []
    for writer in ("write_png", "savefig"):
        (fig,) = plots.figures(paper[1], t_f=1.0, names=("figure2",)).values()
        plots.place(fig)
        if transparent:
            fig.patch.set_alpha(0.0)
        path = tmp_path / f"{writer}.png"
        plots.write_png(fig, path) if writer == "write_png" else fig.savefig(path)
        paths.append(path)
    ours, theirs = (Image.open(p) for p in paths)
    assert ours.size == theirs.size == (round(plots.FIGSIZE[0] * plots.DPI), round(plots.FIGSIZE[1] * plots.DPI))
    assert ours.info["dpi"] == pytest.approx(theirs.info["dpi"])
    rgba = np.asarray(theirs.convert("RGBA"))
    assert (rgba[..., 3] == 255).all() != transparent
    assert ours.mode == ("RGBA" if transparent else "RGB")
    assert np.array_equal(np.asarray(ours), rgba if transparent else rgba[..., :3])
