"""Every public object pickles through its constructor arguments and round-trips to equal
data; controllers round-trip as freshly reset copies; two controllers in two threads run in
parallel and stay bitwise identical to sequential runs; concurrent steps of one controller
are a typed error."""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

import rempc
from rempc.controllers import CtEmpc, CtTempc, CtTmpc


def _same(a, b):
    """Bitwise equality of two objects' data (arrays, floats, nested tuples/lists)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b or (a != a and b != b)


def _data(obj):
    if isinstance(obj, rempc.Polytope):
        return (obj.H, obj.h)
    if isinstance(obj, rempc.Zonotope):
        return (obj.center, obj.generators)
    if isinstance(obj, rempc.NilpotentFeedback):
        return (obj.L, obj.M, obj.N_np)
    if isinstance(obj, rempc.Tightening):
        return (obj.offsets, obj.steady, obj.N, _data(obj.Y))
    if isinstance(obj, rempc.QuadraticResidual):
        return (obj.Q, obj.q, obj.c, obj.param, obj.weight)
    if isinstance(obj, rempc.ResidualCost):
        return (tuple(_data(r) for r in obj.terms), obj.n_params)
    if isinstance(obj, rempc.LinearModel):
        return (obj.A, obj.B, obj.C, obj.D, _data(obj.Y), obj.dt)
    raise TypeError(type(obj))


def _objects(helpers):
    A, B = np.array([[0.5]]), np.array([[1.0]])
    F = rempc.nilpotent_feedback(A, B)
    Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    C, D = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    model, cost = helpers.random_instance(5)
    return [
        Y,
        rempc.Zonotope.box([-1.0], [2.0]),
        F,
        rempc.nilpotent_feedback(
            model.A, model.B, "optimal", C=model.C, D=model.D, Y=model.Y_model, W=model.W
        ),
        rempc.tighten(Y, rempc.Zonotope.box([-0.1], [0.1]), C, D, F, N=3, eps=0.01),
        rempc.QuadraticResidual.affine([1.0, 2.0], 0.5, param=0, weight=0.3),
        cost,
        model,
    ]


def test_public_objects_round_trip_to_equal_data(helpers):
    for obj in _objects(helpers):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
        assert _same(_data(back), _data(obj)), type(obj).__name__


def test_native_cost_pickles_through_its_constructor(helpers):
    _model, cost = helpers.random_instance(5)
    nat = cost.native()
    back = pickle.loads(pickle.dumps(nat))
    z, p = np.linspace(-1, 1, nat.dim), np.array([0.3])
    assert back.value(z, p) == nat.value(z, p)
    assert _same(back.jacobian(z, p), nat.jacobian(z, p))
    red = nat.__reduce__()
    assert red[0] is type(nat) and red[1][1] == nat.n_params


def _run(ctrl, x0, steps, seed):
    rng = np.random.default_rng(seed)
    half = 0.01 * np.ones(ctrl.model.n)
    x, out = np.array(x0, float), []
    for _ in range(steps):
        r = ctrl.step(x, [0.2])
        out.append(r.u.tobytes())
        x = ctrl.model.next_state(x, r.u, rng.uniform(-half, half))
    return out


@pytest.mark.parametrize("cls", [CtTempc, CtEmpc, CtTmpc])
def test_controller_round_trips_as_a_reset_copy(helpers, cls):
    model, cost = helpers.random_instance(7)
    ctrl = cls(model, cost, N=5)
    x0 = 0.1 * np.ones(model.n)
    _run(ctrl, x0, 3, 0)  # a warm controller is pickled
    ctrl.fail_next = 1
    back = pickle.loads(pickle.dumps(ctrl))
    assert type(back) is cls and back.fail_next == 1 and back.plan is None
    assert _same(back.offsets, ctrl.offsets) and back.N == ctrl.N
    back.fail_next = ctrl.fail_next = 0
    ctrl.reset()
    assert _run(back, x0, 6, 1) == _run(ctrl, x0, 6, 1)


def test_tracking_weights_survive_pickling(helpers):
    model, cost = helpers.random_instance(7)
    ctrl = CtTmpc(model, cost, N=5)
    ctrl.set_tracking_weights(2.0, 3.0)
    back = pickle.loads(pickle.dumps(ctrl))
    assert _same(back.Q, ctrl.Q) and _same(back.R, ctrl.R)


def test_two_controllers_in_two_threads_equal_sequential_runs(helpers):
    model, cost = helpers.random_instance(11)
    x0 = 0.2 * np.ones(model.n)
    seq = [_run(CtTempc(model, cost, N=8), x0, 25, s) for s in (1, 2)]
    ctrls = [CtTempc(model, cost, N=8) for _ in range(2)]
    got: list = [None, None]
    errors: list = []

    def work(i):
        try:
            got[i] = _run(ctrls[i], x0, 25, i + 1)
        except Exception as e:  # noqa: BLE001 - re-raised in the main thread
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert got == seq  # bitwise: the bytes of every input


def test_native_solve_releases_the_gil(helpers, native):
    """With a 0.2 s switch interval the main thread would keep the GIL through a
    (millisecond) solve that held it, so a counting thread advances during the solve only
    if the solve releases the GIL."""
    import sys

    model, cost = helpers.random_instance(11)
    ctrl = CtTempc(model, cost, N=60, backend="native")
    args = (0.2 * np.ones(model.n), np.array([0.2]), np.zeros(model.n), np.zeros(model.m))
    counter = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            counter[0] += 1

    t = threading.Thread(target=spin)
    old = sys.getswitchinterval()
    t.start()
    try:
        ctrl._solver.solve(*args)  # let the thread start
        sys.setswitchinterval(0.2)
        advanced = 0
        for _ in range(20):  # a loaded machine may not schedule the thread every time
            c0 = counter[0]
            ctrl._solver.reset_warm_start()
            ctrl._solver.solve(*args)
            advanced += counter[0] > c0
    finally:
        sys.setswitchinterval(old)
        stop.set()
        t.join()
    assert advanced >= 1


def test_concurrent_steps_of_one_controller_raise(helpers):
    model, cost = helpers.random_instance(11)
    ctrl = CtTempc(model, cost, N=8)
    x0 = 0.2 * np.ones(model.n)
    ctrl._stepping.acquire()  # as if another thread were inside step
    try:
        with pytest.raises(rempc.ConcurrentStepError, match="another thread"):
            ctrl.step(x0, [0.2])
    finally:
        ctrl._stepping.release()
    ctrl.step(x0, [0.2])  # free again
    # and for real: many threads hammering one controller either step or raise the error
    outcomes: list[str] = []

    def hammer():
        for _ in range(20):
            try:
                ctrl.step(x0, [0.2])
                outcomes.append("ok")
            except rempc.ConcurrentStepError:
                outcomes.append("busy")

    threads = [threading.Thread(target=hammer) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(outcomes) == 60 and "ok" in outcomes
