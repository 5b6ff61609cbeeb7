"""The README's Python example runs as printed."""

import re

from conftest import ROOT, YASUKAWA


def test_readme_python_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "import gvc_pin as gp" in b]
    assert blocks, "the README has no Python API example"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(blocks[0].replace("robots/yasukawa.urdf", str(YASUKAWA)), namespace)
    assert not namespace["partial"].success and "diverged" in namespace["partial"].message
    builtin = {"classical", "gvc", "nqv", "computed-torque", "pd-gravity", "gvc-pd", "adaptive", "adaptive-gvc"}
    assert builtin <= set(namespace["noisy"])
    assert all(r.params["torque_limit"] == [300.0] * 3 for r in namespace["noisy"].values())
    assert (tmp_path / "gvc.csv").is_file()
    assert namespace["res"].yinv_norm.min() > 1
