"""README.md runs as written: every ```python block, and every shell block's commands exist."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README, flags=re.S | re.M)
PYTHON = [code for lang, code in BLOCKS if lang == "python"]
SHELL = [code for lang, code in BLOCKS if lang in ("bash", "sh", "shell", "console")]


def test_readme_has_the_set_up_commands() -> None:
    commands = [ln.strip() for code in SHELL for ln in code.splitlines()]
    assert 'pip install -e ".[test]"' in commands
    assert "pytest" in commands and "graspkit demo" in commands
    assert len(PYTHON) >= 3


def test_python_blocks_run_verbatim(tmp_path) -> None:
    # One session, top to bottom, as a reader pastes them; in an empty folder (no relative files).
    script = "\n\n".join(PYTHON)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    assert "\nauto [" in out                          # the camera-frame block estimated up
    assert "reachable;" in out


def _commands(code: str) -> list[list[str]]:
    cmds = []
    for line in code.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            cmds.append(shlex.split(line))
    return cmds


@pytest.mark.parametrize("argv", [c for code in SHELL for c in _commands(code)], ids=lambda c: " ".join(c[:3]))
def test_shell_commands_exist(argv: list[str], capsys) -> None:
    if argv[0] != "graspkit":
        assert shutil.which(argv[0]) is not None, f"{argv[0]} is not on PATH"
        return
    from graspkit.cli import main

    sub = []
    for word in argv[1:]:  # the subcommand path: words up to the first option or file name
        if word.startswith("-") or "." in word or "/" in word:
            break
        sub.append(word)
    assert sub, argv
    with pytest.raises(SystemExit) as exc:
        main([*sub, "--help"])
    assert exc.value.code == 0
    assert "usage: graspkit " + " ".join(sub) in " ".join(capsys.readouterr().out.split())
