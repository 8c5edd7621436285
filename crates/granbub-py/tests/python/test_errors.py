"""Bad input raises ValueError naming the Python argument, with the CLI's message."""

import subprocess

import numpy as np
import pytest

import granbub


@pytest.mark.parametrize(
    "call,arg,flag",
    [
        (lambda: granbub.gas_shift(-1.0), "d_star", ["--d-star=-1"]),
        (lambda: granbub.gas_shift(1.5, 1.5), "w_star", ["--d-star=1.5", "--w-star=1.5"]),
        (lambda: granbub.neutral_buoyancy(1.5, eps=1.2), "eps", ["--d-star=1.5", "--eps=1.2"]),
        (lambda: granbub.regime(1.5, -0.5), "drho_star", ["--d-star=1.5", "--drho=-0.5"]),
        (lambda: granbub.gas_shift(1.5, re_b=0.0), "re_b", ["--d-star=1.5", "--re-b=0"]),
        (lambda: granbub.gas_shift(1.5, re_b=88.0, ar_b=-3.0), "ar_b", ["--d-star=1.5", "--re-b=88", "--ar-b=-3"]),
        (lambda: granbub.gas_shift(float("nan")), "d_star", ["--d-star=NaN"]),
    ],
)
def test_value_error_names_the_argument_and_matches_the_cli(cli, call, arg, flag):
    with pytest.raises(ValueError) as e:
        call()
    msg = str(e.value)
    assert msg.startswith(f"{arg}: "), msg
    r = subprocess.run([str(cli), "model", *flag], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert msg[len(arg) + 2 :] in r.stderr, (msg, r.stderr)


def test_array_errors_say_which_element():
    with pytest.raises(ValueError, match=r"^w_star: .*element 2 of the broadcast inputs"):
        granbub.gas_shift(1.5, np.array([0.1, 0.2, 1.0]))
    with pytest.raises(ValueError, match=r"^d_star: the shapes do not broadcast"):
        granbub.gas_shift(np.ones(3), np.full(2, 0.1))
    with pytest.raises(ValueError, match=r"^w_star: expected a number"):
        granbub.neutral_buoyancy(1.5, "wide")
    with pytest.raises(ValueError, match=r"^rho_b: "):
        granbub.u_mf(rho_b=1.0)
    with pytest.raises(ValueError, match=r"^re_b: the model gives no finite"):
        granbub.gas_shift(1.5, re_b=1e308)
    with pytest.raises(ValueError, match=r"^re_b: the model gives no finite"):
        granbub.neutral_buoyancy(1.5, re_b=1e308)


def test_case_errors_name_the_key(tmp_path):
    with pytest.raises(ValueError, match=r"cluster\.d_sta.*d_star"):
        granbub.Case.builtin("demo").set(**{"cluster.d_sta": 2})
    with pytest.raises(ValueError, match=r"cluster\.d_star"):
        granbub.Case.builtin("demo").set(**{"cluster.d_star": -2})
    with pytest.raises(ValueError, match=r"unknown case `dem`.*demo"):
        granbub.Case.builtin("dem")
    with pytest.raises(ValueError, match=r"^threads: "):
        granbub.run(granbub.Case.builtin("demo"), out=tmp_path / "r", threads=0)
    with pytest.raises(ValueError, match=r"^dir: "):
        granbub.open_run(tmp_path / "missing")
    # A folder that holds another run is refused (as the CLI's --out).
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "summary.json").write_text("{}")
    with pytest.raises(ValueError, match=r"--force|force"):
        granbub.run(granbub.Case.builtin("demo"), out=tmp_path / "taken", progress=False, log=False)
