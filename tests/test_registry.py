"""The controller registry: any number of controllers, one registered here goes through every output."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gvc_pin
from gvc_pin.cli import main
from gvc_pin.controllers import available_controllers, controller_class, register_controller
from gvc_pin.results import load_results, read_summary

from conftest import YASUKAWA as _YASUKAWA

YASUKAWA = str(_YASUKAWA)

BUILT_IN = ("classical", "gvc", "nqv", "computed-torque", "pd-gravity", "gvc-pd", "adaptive", "adaptive-gvc")


class GravityOnly(gvc_pin.Controller):
    """τ = G + 2 K_D s: a controller defined in a test module, known to nothing else."""

    law = "τ = G + 2 K_D s"
    source = "tests/test_registry.py"

    def torque(self, ws, t, q, v, ref):
        s, _ = self.sliding(q, v, ref)
        return pin.computeGeneralizedGravity(self.model, ws.data, q) + 2.0 * self.K_D * s


@pytest.fixture(autouse=True, scope="module")
def gravity_only():
    """GravityOnly registered for this module's tests only (other modules see the built-ins alone)."""
    from gvc_pin.controllers import registry

    register_controller("test-gravity-only")(GravityOnly)
    yield GravityOnly
    del registry._registry["test-gravity-only"]


def test_built_in_controllers_are_registered_in_order():
    assert available_controllers()[: len(BUILT_IN)] == BUILT_IN


def test_list_controllers_prints_name_law_and_source(capsys):
    assert main(["--list-controllers"]) == 0
    out = capsys.readouterr().out
    for name in BUILT_IN:
        cls = controller_class(name)
        assert re.search(rf"^{re.escape(name)} +{re.escape(cls.law)}$", out, re.M) and cls.source in out
    assert "τ = G + 2 K_D s" in out


def test_bad_registrations_are_refused():
    with pytest.raises(ValueError, match="lower-case words"):
        register_controller("Not A Name")
    with pytest.raises(ValueError, match="registered already"):

        @register_controller("gvc")
        class Other(gvc_pin.Controller):
            pass

    with pytest.raises(TypeError, match="Controller subclass"):
        register_controller("not-a-class")(object)


@pytest.mark.parametrize("spec", ["nope", "classical,nope", ","])
def test_unknown_controller_is_one_line(spec, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        main([YASUKAWA, "--controller", spec, "--out", str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controller" in err[0]
    if "nope" in spec:
        assert "'nope'" in err[0] and "gvc-pd" in err[0]  # names the known ones


def test_all_controllers_run_and_write_every_file(tmp_path, capsys):
    out = tmp_path / "all"
    assert main([YASUKAWA, "--controller", "all", "--duration", "0.3", "--out", str(out), "--no-plots"]) == 0
    table = capsys.readouterr().out
    names = available_controllers()
    assert {p.stem for p in out.glob("*.csv")} == set(names)
    assert read_summary(out).controllers == names
    header = next(line for line in table.splitlines() if line.startswith("t [s]"))
    for name in names:  # one column per controller, under its label
        assert gvc_pin.controllers.style(name).label in header
    results = load_results(out)
    assert list(results) == list(names)
    # the paper's two laws are unchanged by the company of the others
    alone = gvc_pin.run(gvc_pin.load_robot(YASUKAWA), gvc_pin.paper_scenario().with_(duration=0.3))
    for name, r in alone.items():
        np.testing.assert_array_equal(results[name].q, r.q)


def test_a_registered_controller_goes_through_every_output(tmp_path, capsys):
    """Table, CSV, summary.json, --from, figures and the 3-D page, with no edit anywhere else."""
    out = tmp_path / "mine"
    argv = [YASUKAWA, "--controller", "classical,test-gravity-only", "--duration", "0.4", "--out", str(out), "--html"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "test-gravity-only" in table
    r = load_results(out)["test-gravity-only"]
    assert r.label == "test-gravity-only" and r.params["kd"] == [9.0] * 3
    # the law, checked on the file: τ = G + 2 K_D (θ̃̇ + Λ θ̃) at every recorded row
    model = gvc_pin.load_robot(YASUKAWA).model
    data = model.createData()
    s = (r.v_des - r.v) + 12.0 * (r.q_des - r.q)
    G = np.array([pin.computeGeneralizedGravity(model, data, q) for q in r.q])
    np.testing.assert_allclose(r.tau, G + 18.0 * s, rtol=1e-12, atol=1e-9)
    assert (out / "comparison.png").is_file() and (out / "animation.html").is_file()
    assert "test-gravity-only" in (out / "animation.html").read_text()
    doc = json.loads((out / "summary.json").read_text())
    assert doc["controllers"] == ["classical", "test-gravity-only"]
    again = tmp_path / "again"
    assert main(["--from", str(out / "summary.json"), "--out", str(again), "-q", "--no-plots"]) == 0
    assert (again / "test-gravity-only.csv").read_bytes() == (out / "test-gravity-only.csv").read_bytes()


def test_a_plug_in_registers_through_its_entry_point(tmp_path):
    """A package that declares ``[project.entry-points."gvc_pin.controllers"]`` is found by gvc-sim."""
    (tmp_path / "my_law.py").write_text(
        textwrap.dedent(
            """
            import pinocchio as pin
            import gvc_pin

            class Plugged(gvc_pin.Controller):
                law = "τ = G + K_D s (plug-in)"
                source = "my_law package"

                def torque(self, ws, t, q, v, ref):
                    s, _ = self.sliding(q, v, ref)
                    return pin.computeGeneralizedGravity(self.model, ws.data, q) + self.K_D * s
            """
        )
    )
    dist = tmp_path / "my_law-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-law\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[gvc_pin.controllers]\nplugged = my_law:Plugged\n")
    env = {"PYTHONPATH": f"{tmp_path}:{Path(gvc_pin.__file__).parents[1]}", "PATH": "/usr/bin:/bin"}
    code = "import sys; from gvc_pin.cli import main; sys.exit(main())"
    listed = subprocess.run(
        [sys.executable, "-c", code, "--list-controllers"], capture_output=True, text=True, env=env, timeout=120
    )
    assert listed.returncode == 0 and re.search(r"^plugged +τ = G \+ K_D s \(plug-in\)$", listed.stdout, re.M)
    argv = [YASUKAWA, "--controller", "plugged", "--duration", "0.1", "--no-plots", "-q", "--out", str(tmp_path / "o")]
    ran = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, env=env, timeout=120)
    assert ran.returncode == 0, ran.stderr
    assert (tmp_path / "o" / "plugged.csv").is_file()
