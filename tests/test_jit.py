"""binpick.jit: a kernel starts numba on first use, runs interpreted inside ``interpreted()`` while
numba has not started, and a kernel that calls another is compiled with its callee bound."""

import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("numba")

MODULE = """
from binpick import jit


def _half_py(x):
    return 0.5 * x


def _twice_half_plus_py(x, y):
    return _half(x) + _half(x) + y


def _numpy_half(x):
    return x / 2.0


_half = jit.kernel(_half_py, _numpy_half)
twice_half_plus = jit.kernel(_twice_half_plus_py)
"""

CHECK = """
    import sys
    sys.path.insert(0, FOLDER)
    import kernels_under_test as k
    from binpick import jit
    with jit.interpreted():
        assert k.twice_half_plus(3.0, 1.0) == 4.0 and k._half(3.0) == 1.5
    assert "numba" not in sys.modules, "interpreted kernels started numba"
    assert k.twice_half_plus(5.0, 1.0) == 6.0  # outside: compiled, with its callee compiled and bound
    assert "numba" in sys.modules and k.twice_half_plus._dispatcher is not None
    assert k._half._dispatcher is not None  # the callee was compiled with its caller
    with jit.interpreted():  # numba runs already: the compiled kernels serve
        assert k.twice_half_plus(7.0, 0.0) == 7.0 and k._half._dispatcher is not None
    print("ok")
"""


@pytest.mark.slow  # a process that compiles
def test_kernels_start_numba_on_first_use_and_interpreted_scopes_do_not(tmp_path):
    (tmp_path / "kernels_under_test.py").write_text(MODULE)
    code = textwrap.dedent(CHECK).replace("FOLDER", repr(str(tmp_path)))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
