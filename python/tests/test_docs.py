"""docs/python.md's worked example, run as written (its shell block through the CLI, then its Python blocks)."""

import pathlib
import re
import shlex

from conftest import ROOT

DOC = ROOT / "docs" / "python.md"


def blocks(lang):
    text = DOC.read_text()
    section = text[text.index("## A worked example"):text.index("## Tests")]
    return re.findall(rf"```{lang}\n(.*?)```", section, flags=re.S)


def test_worked_example_runs(cli, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (shell,) = blocks("sh")
    for line in shell.strip().splitlines():
        args = shlex.split(line)
        assert args[0] == "dynid", line
        cli.run(*args[1:], cwd=tmp_path)
    code = blocks("python")
    assert len(code) == 2
    scope = {}
    for c in code:
        exec(compile(c, str(DOC), "exec"), scope)
    out = capsys.readouterr().out
    assert "M2" in out  # the C3D recording of S2's M2 is recognised as S1's M2
    assert pathlib.Path("S2_identified.urdf").is_file()
    assert scope["w"].shape[1] == 6
    assert 57.5 < scope["res"].total_mass < 58.5
