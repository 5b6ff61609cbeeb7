"""The examples of the README and of the documentation pages (docs/*.md) run as printed.

Every ```python block runs (in a fresh interpreter, from an empty directory), unless the line
before it is an HTML comment ``<!-- not run: REASON -->``. Every ``gvc-sim`` and ``gvc-study``
command of a ```bash block parses with the program's own parser, so no page shows an option
that does not exist.
"""

import re
import shlex
import subprocess
import sys

import pytest

from gvc_pin.cli import build_parser
from gvc_pin.study.cli import build_parser as build_study_parser

from conftest import ROOT, YASUKAWA

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_BLOCK = re.compile(r"(?:^(<!--[^\n]*-->)\n)?^```(\w+)\n(.*?)^```", flags=re.S | re.M)


def _blocks(language: str) -> list[tuple[str, int, str]]:
    """(page, block number, code) of every block in ``language`` that is to be run."""
    found = []
    for page in PAGES:
        for i, m in enumerate(_BLOCK.finditer(page.read_text())):
            comment, lang, code = m.groups()
            if lang == language and not (comment and "not run" in comment):
                found.append((page.name, i, code))
    return found


def _commands(code: str) -> list[list[str]]:
    """The gvc-sim and gvc-study command lines of a shell block (continuations joined, comments dropped)."""
    commands = []
    for line in code.replace("\\\n", " ").splitlines():
        for part in re.split(r"&&|;|\|", line.split(" #")[0]):
            words = shlex.split(part, comments=True)
            if words and words[0].rsplit("/", 1)[-1] in ("gvc-sim", "gvc-study"):
                commands.append(words)
    return commands


PYTHON = _blocks("python")
API = next(c for p, _, c in PYTHON if p == "python.md" and "import gvc_pin as gp" in c)
SHELL = [(page, i, words) for page, i, code in _blocks("bash") for words in _commands(code)]


def test_there_are_examples():
    assert any(page == "python.md" for page, _, _ in PYTHON), "the Python API page has no runnable example"
    assert any(words[0].endswith("gvc-study") for _, _, words in SHELL)


OTHERS = [(p, i, c) for p, i, c in PYTHON if c != API]  # the API example runs in test_api_example_results


@pytest.mark.parametrize(("page", "block", "code"), OTHERS, ids=[f"{p}-{i}" for p, i, _ in OTHERS])
def test_python_example_runs(page, block, code, tmp_path):
    code = code.replace("robots/yasukawa.urdf", str(YASUKAWA))
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, f"{page}, block {block}:\n{done.stderr[-2000:]}"


@pytest.mark.parametrize(("page", "block", "words"), SHELL, ids=[f"{p}-{i}" for p, i, _ in SHELL])
def test_shell_example_parses(page, block, words):
    parser = build_study_parser() if words[0].endswith("gvc-study") else build_parser()
    try:
        parser.parse_args(words[1:])
    except SystemExit as exc:
        assert exc.code == 0, f"{page}, block {block}: {shlex.join(words)} does not parse"


def test_api_example_results(tmp_path, monkeypatch):
    """The Python API page's example computes what its comments say."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(API.replace("robots/yasukawa.urdf", str(YASUKAWA)), namespace)
    assert not namespace["partial"].success and "diverged" in namespace["partial"].message
    builtin = {"classical", "gvc", "nqv", "computed-torque", "pd-gravity", "gvc-pd", "adaptive", "adaptive-gvc"}
    assert builtin <= set(namespace["noisy"])
    assert all(r.params["torque_limit"] == [300.0] * 3 for r in namespace["noisy"].values())
    assert (tmp_path / "gvc.csv").is_file()
    assert namespace["res"].yinv_norm.min() > 1


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_code_block_of_a_page_closes_on_a_line_of_its_own(page):
    """A closing fence with text after it does not close the block: Markdown renders the rest of
    the page as code (and the examples after it go untested)."""
    inside, opened = False, 0
    for number, line in enumerate(page.read_text().splitlines(), start=1):
        if not line.lstrip().startswith("```"):
            continue
        if inside:
            assert line.strip() == "```", f"{page.name}:{number}: a closing fence with text after it: {line!r}"
        else:
            opened = number
        inside = not inside
    assert not inside, f"{page.name}:{opened}: a code block that never closes"
