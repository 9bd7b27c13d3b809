"""The type check (mypy, configured in pyproject.toml) passes on the package against the C++
core's stubs (python/langrrt/_core.pyi), fails on a real type error against them, and the stub
names what the extension defines."""

import subprocess
import sys
from pathlib import Path


from langrrt import _core

ROOT = Path(__file__).resolve().parents[2]
STUB = ROOT / "python" / "langrrt" / "_core.pyi"


def _mypy(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_the_package_type_checks_against_the_stubs():
    r = _mypy()
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_wrong_call_into_the_core_fails_the_check(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from langrrt import _core\n\n\n"
                   "def f(w: _core.World) -> int:\n"
                   "    s = w.initial_state()\n"
                   "    return w.extend(s, 0.1)\n")  # State | None is no int; a number is no move
    r = _mypy("--config-file", str(ROOT / "pyproject.toml"), str(bad))
    assert r.returncode == 1, r.stdout
    assert 'Incompatible return value type (got "State | None", expected "int")' in r.stdout
    assert 'Argument 2 to "extend" of "World"' in r.stdout


def test_the_stub_names_what_the_extension_defines():
    text = STUB.read_text()
    public = {n for n in dir(_core) if not n.startswith("__")} - {"_set_constant"}
    missing = {n for n in public if f"def {n}(" not in text and f"class {n}" not in text and f"{n}:" not in text}
    assert not missing, f"_core.pyi lacks {sorted(missing)} (regenerate: stubgen -m langrrt._core, then narrow)"
    assert "def _set_constant(" in text
