"""MuJoCo as a second independent oracle beside Pinocchio: its Jacobians, g(q) and M(q) equal velkin's to 1e-10 on
the URDFs of the tests (through MuJoCo's own URDF compiler) and on built-ins built with MjSpec from velkin's chain;
a model on which the two disagree is refused, naming the difference."""
from pathlib import Path

import numpy as np
import pytest

import velkin_core
from velkin_core.dynamics import gravity_torques, mass_matrix
from velkin_core.errors import VelkinError
from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_nodes.sim_model import SimModel, check_configurations, disagreement

UR5E_URDF = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()
GRIPPER_URDF = (Path(velkin_core.__file__).parents[1] / "test" / "data" / "arm_with_gripper.urdf").read_text()
TOL = 1e-10

# (id, robot spec, tip, URDF given to MuJoCo or None for MjSpec from velkin's chain)
MODELS = [
    ("ur5e.urdf", UR5E_URDF, None, UR5E_URDF),
    ("arm_with_gripper.urdf", GRIPPER_URDF, "tool0", GRIPPER_URDF),  # camera, flange, fingers (one mimic) off the chain
    ("arm_with_gripper.urdf cut at link4", GRIPPER_URDF, "link4", GRIPPER_URDF),  # the rest of the arm carried
    ("ur5e (DH)", "ur5e", None, None),
    ("panda (modified DH)", "panda", None, None),
]


def configurations(robot, count=12, seed=3):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi, size=(count, robot.n))


@pytest.fixture(scope="module", params=MODELS, ids=[m[0] for m in MODELS])
def model(request):
    _, spec, tip, urdf = request.param
    robot = load_robot(spec, tip=tip)
    return robot, SimModel(robot, urdf=urdf)


def test_jacobians_of_every_link_and_the_tool_agree(model):
    robot, sim = model
    worst = 0.0
    for q in configurations(robot):
        sim.reset(q)
        np.testing.assert_allclose(sim.jacobian(), jacobian(robot, q), rtol=0, atol=TOL)
        np.testing.assert_allclose(sim.jacobian(frame="tool"), jacobian(robot, q, frame="tool"), rtol=0, atol=TOL)
        for joint in robot.joints:
            ours = jacobian(robot, q, link=joint.link)
            np.testing.assert_allclose(sim.jacobian(joint.link), ours, rtol=0, atol=TOL)
            if sim.body_of_link_frame:  # a URDF link's body frame is its link frame: mj_jacBody too
                np.testing.assert_allclose(sim.body_jacobian(joint.link), ours, rtol=0, atol=TOL)
        worst = max(worst, np.abs(sim.tool_pose() - fk(robot, q)).max())
    assert worst <= TOL


def test_gravity_torques_and_mass_matrix_agree(model):
    robot, sim = model
    for q in configurations(robot):
        g = gravity_torques(robot, q)
        assert np.abs(g).max() > 0.1  # the arm weighs: the comparison is not of zeros
        np.testing.assert_allclose(sim.gravity_torques(q), g, rtol=0, atol=TOL)
        np.testing.assert_allclose(sim.mass_matrix(q), mass_matrix(robot, q), rtol=0, atol=TOL)


def test_tool_twist_is_the_jacobian_times_the_joint_velocities(model):
    robot, sim = model
    rng = np.random.default_rng(5)
    for q in configurations(robot, count=4):
        qd = rng.uniform(-1, 1, robot.n)
        sim.reset(q, qd)
        np.testing.assert_allclose(sim.tool_twist(), jacobian(robot, q) @ qd, rtol=0, atol=TOL)


def test_urdf_limits_and_damping_come_through_mujocos_compiler():
    urdf = GRIPPER_URDF.replace('<joint name="j2" type="revolute">', '<joint name="j2" type="revolute">\n    <dynamics damping="0.7" friction="0.2"/>')
    robot = load_robot(urdf, tip="tool0")
    sim = SimModel(robot, urdf=urdf)
    np.testing.assert_array_equal(sim.effort_limits, robot.effort_limits)
    m = sim.model
    np.testing.assert_allclose(m.jnt_range[:, 0], robot.lower)
    np.testing.assert_allclose(m.jnt_range[:, 1], robot.upper)
    assert m.dof_damping[1] == 0.7 and m.dof_frictionloss[1] == 0.2 and m.dof_damping[0] == 0.0
    assert disagreement(sim, robot, check_configurations(robot, np.zeros(robot.n))) is None


def tetrahedron_stl(path):
    """A binary STL of a small tetrahedron (80-byte header, count, 50 bytes a triangle)."""
    import struct

    v = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for f in faces:
        data += struct.pack("<12fH", 0, 0, 0, *v[f[0]], *v[f[1]], *v[f[2]], 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def test_meshes_on_disk_are_kept_and_the_others_left_out(tmp_path):
    tetrahedron_stl(tmp_path / "meshes" / "forearm.stl")
    urdf = UR5E_URDF.replace(
        '<link name="shoulder_link">',
        '<link name="shoulder_link">\n    <collision><geometry><mesh filename="package://nowhere/meshes/shoulder.stl"/></geometry></collision>', 1
    ).replace('<link name="forearm_link">', '<link name="forearm_link">\n    <collision><geometry><mesh filename="meshes/forearm.stl"/></geometry></collision>', 1)
    lines = []
    robot = load_robot(urdf)
    sim = SimModel(robot, urdf=urdf, urdf_dir=str(tmp_path), log=lines.append)
    assert sim.left_out == ["package://nowhere/meshes/shoulder.stl"]
    assert len(lines) == 1 and "1 mesh(es) not on disk" in lines[0] and "shoulder.stl" in lines[0]
    assert sim.model.nmesh == 1 and sim.model.ngeom == 1  # beside the URDF: kept (geometry never acts: no contacts)
    q = configurations(robot, count=1)[0]
    np.testing.assert_allclose(sim.mass_matrix(q), mass_matrix(robot, q), rtol=0, atol=TOL)  # inertia from <inertial> only


def test_a_disagreement_is_named():
    robot = load_robot(UR5E_URDF)
    # velkin reads a <limit> without lower/upper as [0, 0] (the URDF specification); MuJoCo as unlimited.
    unlimited = UR5E_URDF.replace('<limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>',
                                  '<limit velocity="3.141592653589793" effort="28"/>', 1)
    other = load_robot(unlimited)
    problem = disagreement(SimModel(other, urdf=unlimited), other, check_configurations(other, np.zeros(6)))
    assert problem.startswith("joint 'wrist_1_joint': position limits [0, 0] in velkin's model, none in MuJoCo's"), problem
    # A tool frame moved by 1 mm in the URDF MuJoCo compiles, not in velkin's model.
    moved = UR5E_URDF.replace('<origin xyz="0 0.0996 0" rpy="-1.5707963267948966 0 0"/>', '<origin xyz="0 0.0986 0" rpy="-1.5707963267948966 0 0"/>')
    assert moved != UR5E_URDF
    problem = disagreement(SimModel(robot, urdf=moved), robot, check_configurations(robot, np.zeros(6)))
    assert problem.startswith("the tool pose at q = [0, 0, 0, 0, 0, 0] differs by 0.001 m"), problem


def test_models_mujoco_cannot_simulate_are_refused_naming_why():
    with pytest.raises(VelkinError, match="no inertial parameters .* 'link1'"):
        SimModel(load_robot("elbow"))
    with pytest.raises(VelkinError, match="MuJoCo cannot compile the model of 'puma560': .*inertia.*link3"):
        SimModel(load_robot("puma560"))  # the published link-3 tensor breaks the triangle inequality
