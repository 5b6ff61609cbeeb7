"""Figures 2-4: the returned Figure objects show the paper's panels with the run's data.

The checks read the data back from the artists (not pixels) and compare it with facts computed
here a second way (norms from θ_d − θ, ½ θ̇ᵀ M θ̇ from Pinocchio's CRBA, N_1 = M_11, u_N = θ̇_N)
or stated in the paper (θi, θf, |θ̇_d|max = 5.89 rad/s, ‖Υ⁻¹‖ > 1, K_GVC < K_CL after t_f).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin import load_robot, paper_scenario, plots, run
from gvc_pin.scenario import default_scenario

URDF = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"
REFERENCE_GIDS = {"t_f", "one", "zero", "legend"}
LOG_PANELS = {"figure2": {3}, "figure3": {0}, "figure4": {3}}
THETA_I = np.array([np.pi / 3, np.pi, -np.pi / 2])
THETA_F = np.array([-2 * np.pi / 3, 0.0, np.pi / 2])


@pytest.fixture(scope="module")
def paper():
    robot = load_robot(URDF)
    return robot, run(robot, paper_scenario())


@pytest.fixture(scope="module")
def figs(paper):
    return plots.figures(paper[1], t_f=1.0)


def data_lines(ax):
    """The lines carrying data (not t_f markers, reference lines or legend proxies)."""
    return [ln for ln in ax.get_lines() if ln.get_gid() not in REFERENCE_GIDS]


def line(ax, label):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return np.asarray(found.get_xdata(), float), np.asarray(found.get_ydata(), float)


def test_every_figure_is_four_titled_panels_with_units_legends_and_size(figs):
    assert set(figs) == {"figure2", "figure3", "figure4"}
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
    for label, r in ((r"$\|\tilde\theta\|$, GVC", results["gvc"]), (r"$\|\tilde\theta\|$, CL", results["classical"])):
        _, norm = line(d, label)
        np.testing.assert_allclose(norm, np.linalg.norm(r.q_des - r.q, axis=1), rtol=1e-14)
        assert norm[0] == pytest.approx(0.2 * np.sqrt(3))  # start offset Δ = 0.2 rad on every joint
    # Section 4: after about 1 s the GVC error norm is distinctly smaller
    _, gvc = line(d, r"$\|\tilde\theta\|$, GVC")
    _, cl = line(d, r"$\|\tilde\theta\|$, CL")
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

    _, k_gvc = line(d, "$K$, GVC")
    _, k_cl = line(d, "$K$, CL")
    assert np.isnan(k_gvc[0])  # K(0) = 0 is not drawn on the log axis
    assert np.all(k_gvc[300:] < k_cl[300:])  # Section 4: after t_f GVC reduces K faster


def test_one_controller_draws_what_exists_and_notes_the_rest(paper):
    _, results = paper
    only_gvc = plots.figures({"gvc": results["gvc"]}, t_f=1.0)
    assert all(len(f.axes) == 4 for f in only_gvc.values())
    c = only_gvc["figure2"].axes[2]
    assert data_lines(c) == [] and any(t.get_gid() == "missing" for t in c.texts)
    assert len(data_lines(only_gvc["figure2"].axes[3])) == 1
    only_cl = plots.figures({"classical": results["classical"]}, t_f=1.0)
    fig3 = only_cl["figure3"]
    assert [len(data_lines(ax)) for ax in fig3.axes] == [1, 3, 0, 0]
    assert [len(data_lines(ax)) for ax in only_cl["figure4"].axes] == [0, 3, 0, 1]
    with pytest.raises(ValueError, match="no gvc or classical result"):
        plots.figures({})


def test_t_f_is_inferred_from_the_desired_velocity(paper):
    assert plots.infer_t_f(paper[1]["gvc"]) == pytest.approx(1.0)


@pytest.mark.parametrize(("fmt", "magic"), [("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_save_figures_writes_three_files(paper, tmp_path, fmt, magic):
    paths = plots.save_figures(paper[1], tmp_path, fmt, t_f=1.0)
    assert [p.name for p in paths] == [f"figure{i}.{fmt}" for i in (2, 3, 4)]
    for p in paths:
        head = p.read_bytes()[:24]
        assert head.startswith(magic)
        if fmt == "png":  # IHDR: width and height, big-endian, at bytes 16-24
            width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
            assert width >= 1200 and height >= 900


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
