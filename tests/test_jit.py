"""The kernels compiled and interpreted: the same source, the same answers; which mode a
command runs in; the environment's override. Times are in benchmarks/cli.py."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from planner import jit
from planner.approach import ApproachSet, best_approaches
from planner.ik import solve_ik_batch
from planner.model import load_robot

ROOT = pathlib.Path(__file__).resolve().parents[1]

# Random queries, the same in this process (compiled) and in a child (interpreted): tool
# points of random configurations, some moved off, with random axes and approach sets.
_QUERIES = """\
import json, sys
import numpy as np
from planner.approach import ApproachSet, best_approaches
from planner.ik import solve_ik_batch
from planner.model import load_robot

def queries(n=24, seed=5):
    rng = np.random.default_rng(seed)
    robot = load_robot("so101")
    from planner.kinematics import fk_position_axis
    q = rng.uniform(robot.lower, robot.upper, (n, 5))
    P, _ = fk_position_axis(robot.chain, q)
    P = P + rng.normal(0.0, 0.02, P.shape) * (rng.random((n, 1)) < 0.3)
    A = rng.normal(size=(n, 3))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    return robot, np.ascontiguousarray(P), A

def answers():
    robot, P, A = queries()
    out = {"exact": [], "weighted": []}
    for p, a in zip(P, A):
        for st in (ApproachSet.single(a), ApproachSet.within_cone(a, 15.0)):
            ex = best_approaches(robot, p[None], st)[0]
            out["exact"].append([ex.reachable, ex.error_rad, ex.lower_bound_rad])
    b = solve_ik_batch(robot, P, [ApproachSet.single(a) for a in A])
    out["weighted"] = [b.cost.tolist(), b.approach_error_rad.tolist(),
                       b.position_error_m.tolist(), b.q.tolist()]
    return out
"""


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop(jit.ENV, None)
    env.update(extra)
    return env


def _child(code: str, **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=_env(**extra),
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_interpreted_kernels_give_the_compiled_answers():
    code = _QUERIES + (
        "from planner import jit\n"
        "out = answers()\n"
        "out['mode'] = jit.mode()\n"
        "out['numba'] = 'numba' in sys.modules\n"
        "print(json.dumps(out))\n"
    )
    done = _child(code, PLANNER_KERNELS="interpreted")
    assert done.returncode == 0, done.stderr[-2000:]
    got = json.loads(done.stdout)
    assert (got["mode"], got["numba"]) == ("interpreted", False)
    scope: dict = {}
    exec(_QUERIES, scope)
    want = scope["answers"]()
    assert jit.mode() == jit.COMPILED  # this process: the library's default
    assert len(got["exact"]) == len(want["exact"]) == 48
    for g, w in zip(got["exact"], want["exact"], strict=True):
        assert g[0] == w[0]
        if w[0]:
            np.testing.assert_allclose(g[1:], w[1:], rtol=0, atol=1e-9)
    for g, w in zip(got["weighted"], want["weighted"], strict=True):
        np.testing.assert_allclose(np.array(g), np.array(w), rtol=1e-9, atol=1e-12)


_OWN = """\
import json, sys
import planner.cli
sys.argv = ["planner", *sys.argv[1:]]
code = planner.cli.main()
from planner import jit
sys.stderr.write("\\nMODE " + json.dumps({"code": code, "mode": jit.mode(),
    "numba": "numba" in sys.modules}) + "\\n")
"""


def _own(*argv: str, **extra: str) -> dict:
    """``planner ARGV`` as its process's own command line: the exit code, the kernel mode
    and whether numba was imported."""
    done = subprocess.run(
        [sys.executable, "-c", _OWN, *argv],
        cwd=ROOT,
        env=_env(**extra),
        capture_output=True,
        text=True,
        timeout=600,
    )
    line = next((x for x in done.stderr.splitlines() if x.startswith("MODE ")), None)
    assert line is not None, done.stderr[-2000:]
    return json.loads(line[len("MODE ") :])


IK = ("ik", "--target", "0.3388", "0", "0.15", "--approach", "0.866", "0.5", "0", "--json")


def test_one_ik_runs_interpreted_without_numba():
    assert _own(*IK) == {"code": 0, "mode": "interpreted", "numba": False}


def test_a_file_without_a_fix_runs_interpreted():
    got = _own("check", "problems/usb_socket_facing_arm.toml")
    assert got == {"code": 0, "mode": "interpreted", "numba": False}


def test_a_lekiwi_fix_runs_compiled():
    got = _own("check", "problems/fix_lekiwi_valve.toml")
    assert (got["code"], got["mode"], got["numba"]) == (0, "compiled", True)


def test_the_environment_overrides_the_choice():
    got = _own(*IK, PLANNER_KERNELS="compiled")
    assert (got["code"], got["mode"], got["numba"]) == (0, "compiled", True)


def test_a_bad_kernel_mode_is_a_one_line_error():
    done = subprocess.run(
        [sys.executable, "-m", "planner", *IK],
        cwd=ROOT,
        env=_env(PLANNER_KERNELS="fast"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 2
    assert done.stderr == "planner ik: error: PLANNER_KERNELS='fast': use compiled or interpreted\n"


@pytest.mark.parametrize(
    "name", ["usb_socket_facing_arm", "mug_handle_sideways", "wipe_radial_wall"]
)
def test_check_prints_the_same_verdicts_either_way(name):
    outs = []
    for mode in ("compiled", "interpreted"):
        done = subprocess.run(
            [sys.executable, "-m", "planner", "check", f"problems/{name}.toml", "--json"],
            cwd=ROOT,
            env=_env(PLANNER_KERNELS=mode),
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        outs.append(json.loads(done.stdout))
    _same(outs[0], outs[1], name)


def _same(a, b, path: str) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), path
        for k in a:
            if not k.endswith("_ms"):  # times differ
                _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert b == pytest.approx(a, rel=1e-7, abs=1e-9), path
    else:
        assert a == b, path


def test_the_cache_is_warm_after_warm_up():
    # the suite warms the kernels up first (conftest), as the README's first command does
    assert jit.cache_warm()


def test_a_kernel_kept_before_the_choice_forwards_to_the_chosen_one():
    from planner.analytic import kernels as K

    robot = load_robot("so101")
    kept = next(k for k in jit.kernels() if k.__name__ == "wrap_mid")
    assert isinstance(kept, jit.Kernel)
    assert kept(7.0, -1.0, 1.0) == pytest.approx(7.0 - 2 * np.pi)
    assert K.wrap_mid is kept.impl  # the module's own name is the chosen implementation
    assert solve_ik_batch(robot, np.array([[0.25, 0.0, 0.1]]), ApproachSet.vertical()).q.shape
    assert best_approaches(robot, np.array([[0.25, 0.0, 0.1]]), ApproachSet.vertical())


def test_a_fixture_search_compiles_only_when_the_cache_is_warm(tmp_path):
    fix = "problems/fix_placement_usb_side_socket.toml"
    warm = _own("check", fix)
    assert (warm["code"], warm["mode"]) == (0, "compiled")
    # the first run after an install: numba's cache is empty, so it does not wait for
    # the kernels to compile
    cold = _own("check", fix, NUMBA_CACHE_DIR=str(tmp_path))
    assert cold == {"code": 0, "mode": "interpreted", "numba": False}
    assert not any(tmp_path.iterdir())


def test_a_ctrl_c_while_numba_compiles_waits_for_the_compile():
    """A SIGINT while numba holds its compiler lock (a compile or a load from the cache:
    raised in there, it crashed the process with SIGSEGV) is held until the lock is
    released, then raised as KeyboardInterrupt; and Python's handler is back after."""
    import signal
    import time

    from numba.core import event

    assert jit.resolve() == jit.COMPILED  # the test process runs compiled
    event.start_event("numba:compiler_lock")
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs between these statements: it only notes it
        held = True
    except KeyboardInterrupt:
        held = False
    with pytest.raises(KeyboardInterrupt):
        event.end_event("numba:compiler_lock")
    assert held
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_ctrl_c_while_the_kernels_are_bound_waits_for_the_binding():
    """A SIGINT while numba is imported and the kernels bound (the first dispatcher sets
    up LLVM's code generator; cut half-way, the first kernel call crashed the process)
    is held until every kernel is bound, then raised as KeyboardInterrupt."""
    code = """
import os, signal, sys
from planner import jit
import planner.analytic.kernels, planner.ik.kernels  # register the kernels
bind = jit._bind
sent = []
def bind_and_interrupt(k, numba):
    if not sent:
        sent.append(1)
        os.kill(os.getpid(), signal.SIGINT)
    bind(k, numba)
jit._bind = bind_and_interrupt
try:
    jit.resolve("compiled")
except KeyboardInterrupt:
    unbound = [k.__name__ for k in jit.kernels() if k.impl is None]
    print("interrupted after binding; unbound:", len(unbound))
    sys.exit(0)
print("not interrupted")
sys.exit(1)
"""
    env = dict(os.environ)
    env.pop("PLANNER_KERNELS", None)
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    assert r.returncode == 0, r.stdout + r.stderr[-2000:]
    assert "interrupted after binding; unbound: 0" in r.stdout, r.stdout


def test_holding_defers_a_stop_to_the_end_of_the_outermost_block(request):
    """Inside ``holding``, a held_call is a plain call: a SIGINT that arrives in it is
    acted on when the outermost block ends, not when the call returns."""
    import signal
    import time

    from planner.jit import held_call, holding

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    request.addfinalizer(lambda: signal.signal(signal.SIGINT, previous))
    seen = []

    def kernel():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler would run here
        seen.append("kernel")
        return 7

    with pytest.raises(KeyboardInterrupt):
        with holding():
            with holding():
                assert held_call(kernel) == 7
                seen.append("inner block")
            seen.append("outer block")
    assert seen == ["kernel", "inner block", "outer block"]
    assert held_call(lambda: 3) == 3  # and outside a block a call holds on its own again
