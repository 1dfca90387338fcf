"""The one-line API without ``workspace=`` (jacobian, fk, rnea, gravity_torques, mass_matrix): the same bytes as the
workspaces and the batches, a new array the caller owns each call, correct under concurrent threads, the robot's
per-thread workspaces neither leaked nor pickled; and the dynamics batches, computed in chunks on threads, equal
to a loop over their rows."""

import gc
import multiprocessing
import pickle
import threading
import weakref

import numpy as np
import pytest

from velkin_core import VelkinError, fk, gravity_torques, jacobian, load_robot, mass_matrix, rnea
from velkin_core.batches import CHUNK, executor
from velkin_core.dynamics import DynamicsWorkspace, coriolis_matrix, coriolis_torques
from velkin_core.kinematics import FRAMES, KinematicsWorkspace
from velkin_core.thread_workspaces import KEEP

NAMES = ("ur5e", "panda", "puma560")


def states(robot, count, seed=0):
    """count random (q, qd, qdd), each (count, n)."""
    return np.random.default_rng(seed).uniform(-3, 3, (3, count, robot.n))


def same_bytes(a, b):
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def one_line_calls(robot):
    """(name, one-line call f(q, qd, qdd), the same through a workspace) for each function of the one-line API."""
    ws, kinematics = DynamicsWorkspace(robot), {frame: KinematicsWorkspace(robot, frame) for frame in FRAMES}
    calls = [(f"jacobian {frame}", lambda q, qd, qdd, f=frame: jacobian(robot, q, f), lambda q, qd, qdd, f=frame: kinematics[f].jacobian(q))
             for frame in FRAMES]
    return calls + [
        ("fk", lambda q, qd, qdd: fk(robot, q), lambda q, qd, qdd: kinematics["base"].pose(q)),
        ("rnea", lambda q, qd, qdd: rnea(robot, q, qd, qdd), lambda q, qd, qdd: ws.rnea(q, qd, qdd)),
        ("gravity_torques", lambda q, qd, qdd: gravity_torques(robot, q), lambda q, qd, qdd: ws.gravity_torques(q)),
        ("mass_matrix", lambda q, qd, qdd: mass_matrix(robot, q), lambda q, qd, qdd: ws.mass_matrix(q)),
    ]


@pytest.mark.parametrize("name", NAMES)
def test_one_line_results_are_the_workspace_results_and_the_batch_rows_byte_for_byte(name):
    robot = load_robot(name)
    Q, Qd, Qdd = states(robot, 50)
    batches = {f"jacobian {frame}": jacobian(robot, Q, frame) for frame in FRAMES}
    batches.update(fk=fk(robot, Q), rnea=rnea(robot, Q, Qd, Qdd), gravity_torques=gravity_torques(robot, Q), mass_matrix=mass_matrix(robot, Q))
    for what, one_line, in_workspace in one_line_calls(robot):
        for k, x in enumerate(zip(Q, Qd, Qdd)):
            ours = one_line(*x)
            assert same_bytes(ours, in_workspace(*x)), (what, k)
            assert same_bytes(ours, batches[what][k]), (what, k)


@pytest.mark.parametrize("name", NAMES)
def test_each_call_returns_a_new_array_the_caller_owns(name):
    robot = load_robot(name)
    (q1, q2), (qd1, qd2), (qdd1, qdd2) = states(robot, 2, seed=1)
    for what, one_line, _ in one_line_calls(robot):
        first = one_line(q1, qd1, qdd1)
        kept = first.copy()
        assert first.flags.owndata and first.flags.writeable and first.flags.c_contiguous, what
        second = one_line(q2, qd2, qdd2)
        assert not np.shares_memory(first, second), what
        assert same_bytes(first, kept), f"{what}: a later call changed an earlier result"
        first[...] = np.nan  # the caller's to change: no later call sees it
        again = one_line(q1, qd1, qdd1)
        assert same_bytes(again, kept), what
        assert not np.shares_memory(again, first), what


def test_the_functions_given_a_workspace_return_new_arrays_with_its_methods_bytes():
    robot = load_robot("panda")
    ws = DynamicsWorkspace(robot)
    for q, qd, qdd in zip(*states(robot, 20, seed=7)):
        for ours, method in ((rnea(robot, q, qd, qdd, workspace=ws), lambda: ws.rnea(q, qd, qdd)),
                             (gravity_torques(robot, q, workspace=ws), lambda: ws.gravity_torques(q)),
                             (mass_matrix(robot, q, ws), lambda: ws.mass_matrix(q))):
            buffer = method()
            assert same_bytes(ours, buffer) and not np.shares_memory(ours, buffer)
    with pytest.raises(VelkinError, match="workspace: built for robot 'ur5e'"):
        rnea(robot, q, qd, qdd, workspace=DynamicsWorkspace(load_robot("ur5e")))


def test_concurrent_threads_with_different_configurations_each_get_their_own_results():
    robot = load_robot("panda")
    threads, calls = 4, 1000
    Q, Qd, Qdd = states(robot, threads * calls, seed=2)
    cases = one_line_calls(robot)
    expected = {what: [one_line(*x).copy() for x in zip(Q, Qd, Qdd)] for what, one_line, _ in cases}
    start, wrong = threading.Barrier(threads), []

    def work(t):
        start.wait()
        for k in range(t, threads * calls, threads):  # interleaved rows: each thread its own configurations
            for what, one_line, _ in cases:
                if not same_bytes(one_line(Q[k], Qd[k], Qdd[k]), expected[what][k]):
                    wrong.append((what, k))

    workers = [threading.Thread(target=work, args=(t,)) for t in range(threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(timeout=300)
    assert not any(w.is_alive() for w in workers), "a worker hung"
    assert not wrong, wrong[:10]
    mine = [robot.thread_workspaces[w.ident] for w in workers]
    assert all(m.keys() == {"base", "tool", "space", "dynamics"} for m in mine)
    assert len({id(ws) for m in mine for ws in m.values()}) == 4 * threads, "threads shared a workspace"


def test_bad_input_names_the_field_and_leaves_the_workspaces_working():
    robot = load_robot("ur5e")
    good = np.zeros(6)
    for call, field in (
        (lambda: jacobian(robot, np.array([0.0, np.nan, 0, 0, 0, 0])), "q: non-finite value for joint(s) ['shoulder_lift_joint']"),
        (lambda: jacobian(robot, np.zeros(5)), "q: expected 6 values"),
        (lambda: jacobian(robot, good, "bogus"), "frame: 'bogus' is not one of"),
        (lambda: jacobian(robot, good, ["base"]), "frame: ['base'] is not one of"),
        (lambda: fk(robot, np.full(6, np.inf)), "q: non-finite"),
        (lambda: rnea(robot, good, np.zeros(7), good), "qd: expected 6 values"),
        (lambda: rnea(robot, good, good, np.zeros((2, 6))), "qdd: shape (2, 6) does not match q's shape (6,)"),
        (lambda: gravity_torques(robot, [0.0] * 5), "q: expected 6 values"),
        (lambda: mass_matrix(robot, np.array([np.nan] * 6)), "q: non-finite"),
    ):
        with pytest.raises(VelkinError) as error:
            call()
        assert str(error.value).startswith(field), str(error.value)
    assert robot.thread_workspaces[threading.get_ident()].keys() == {"base", "dynamics"}  # no workspace for a bad frame
    q = np.full(6, 0.4)
    assert same_bytes(jacobian(robot, q), KinematicsWorkspace(robot).jacobian(q))
    assert same_bytes(rnea(robot, q, q, q), DynamicsWorkspace(robot).rnea(q, q, q))


def test_other_inputs_still_take_the_general_path():
    robot = load_robot("ur5e")
    q = np.random.default_rng(3).uniform(-2, 2, 6)
    assert same_bytes(jacobian(robot, list(q)), jacobian(robot, q))
    assert same_bytes(rnea(robot, list(q), tuple(q), q), rnea(robot, q, q, q))
    assert same_bytes(gravity_torques(robot, q.astype(np.float32)), gravity_torques(robot, q.astype(np.float32).astype(float)))
    assert jacobian(robot, np.tile(q, (3, 1))).shape == (3, 6, 6)
    assert same_bytes(gravity_torques(robot, q, gravity=[0.0, 0.0, -9.81]), gravity_torques(robot, q))


def test_a_robot_used_by_the_one_line_api_pickles_and_is_freed_when_dropped():
    robot = load_robot("ur5e")
    q = np.full(6, 0.3)
    expected = rnea(robot, q, q, q), jacobian(robot, q)
    copy = pickle.loads(pickle.dumps(robot))
    assert robot.thread_workspaces and copy.thread_workspaces == {} and not copy.chain.flags.writeable
    assert same_bytes(rnea(copy, q, q, q), expected[0]) and same_bytes(jacobian(copy, q), expected[1])
    alive = weakref.ref(robot)
    del robot, copy
    gc.collect()
    assert alive() is None, "the per-thread workspaces keep their robot alive"


@pytest.mark.parametrize("name", NAMES)
def test_batches_in_chunks_equal_a_loop_over_their_rows(name):
    robot = load_robot(name)
    N = 2 * CHUNK + 17  # three chunks, the last one short
    Q, Qd, Qdd = states(robot, N, seed=4)
    rows = range(0, N, 97)
    for batch, one in (
        (rnea(robot, Q, Qd, Qdd), lambda k: rnea(robot, Q[k], Qd[k], Qdd[k])),
        (rnea(robot, Q, Qd, Qdd, wrench=np.arange(6.0), frame="tool"), lambda k: rnea(robot, Q[k], Qd[k], Qdd[k], wrench=np.arange(6.0), frame="tool")),
        (gravity_torques(robot, Q), lambda k: gravity_torques(robot, Q[k])),
        (mass_matrix(robot, Q), lambda k: mass_matrix(robot, Q[k])),
        (coriolis_matrix(robot, Q, Qd), lambda k: coriolis_matrix(robot, Q[k], Qd[k])),
        (coriolis_torques(robot, Q, Qd), lambda k: coriolis_torques(robot, Q[k], Qd[k])),
    ):
        assert all(same_bytes(batch[k], one(k)) for k in rows)
        assert np.isfinite(batch).all()  # every chunk written


def test_a_batch_started_from_a_pool_thread_runs_there_instead_of_waiting_on_the_pool():
    robot = load_robot("ur5e")
    Q = states(robot, 3 * CHUNK, seed=5)[0]
    expected = gravity_torques(robot, Q)
    inner = [executor().submit(gravity_torques, robot, Q) for _ in range(8)]  # more tasks than pool threads
    assert all(same_bytes(f.result(timeout=300), expected) for f in inner)


def _batch_in_child(robot, Q, expected, done):
    done.put(same_bytes(gravity_torques(robot, Q), expected))


def test_a_forked_child_runs_batches_on_its_own_pool():
    robot = load_robot("ur5e")
    Q = states(robot, 3 * CHUNK, seed=6)[0]
    expected = gravity_torques(robot, Q)  # the parent's pool has started its threads
    fork = multiprocessing.get_context("fork")
    done = fork.Queue()
    child = fork.Process(target=_batch_in_child, args=(robot, Q, expected, done))
    child.start()
    try:
        assert done.get(timeout=300) is True
    finally:
        child.join(timeout=60)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0


def test_the_workspaces_of_ended_threads_are_dropped_once_many_are_kept():
    robot = load_robot("ur5e")
    q = np.full(6, 0.2)
    expected = gravity_torques(robot, q)
    for _ in range(3 * KEEP):
        worker = threading.Thread(target=lambda: gravity_torques(robot, q))
        worker.start()
        worker.join(timeout=60)
    assert len(robot.thread_workspaces) <= KEEP + 1
    assert same_bytes(gravity_torques(robot, q), expected)
