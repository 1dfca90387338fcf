"""MuJoCo's model of a velkin robot: built, checked against velkin's, and read in velkin's terms.

The only module of velkin that imports MuJoCo (``mujoco`` from the ``mujoco-core`` wheel: the headless
physics library, numpy only; no viewer, no OpenGL). A URDF goes through MuJoCo's own URDF compiler: inertials,
joint limits, effort limits (``actfrcrange``), ``<dynamics>`` damping and friction come from it, independently of
velkin's parser. A model without a URDF (a DH or PoE built-in, a DH YAML) is built with ``mujoco.MjSpec`` from the
chain T_{i-1,i}(q) = A_i exp([S_i] q_i) B_i and its inertias: a body per link at its joint frame A_i, the link
frame i = that body * B_i.

What velkin treats as rigid is rigid here too: the movable joints off the chain (a gripper's fingers, the rest
of a URDF chain cut short, mimic joints) are removed and their bodies fixed where velkin lumps them
(``Robot.branches.positions``). Bodies keep their geometry only as far as it is on disk (a mesh that is not is
left out, one log line); contacts are off: the simulator is the arm's joint-space dynamics (mass, gravity,
limits, damping), and geometry never acts.

Each chain joint has a MuJoCo actuator (an integrator activation ranging over the position limits, a gain, an
affine bias, its force limited to the URDF effort limit): the joint servo of ``sim_control`` sets them. Frames: MuJoCo's world holds the velkin base frame at the base body's pose; every quantity
this module returns is in velkin's base frame (and gravity is given in it).
"""

import math
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "disable")  # headless: mujoco's import looks for no OpenGL context

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from velkin_core.dynamics import GRAVITY, require_inertia  # noqa: E402
from velkin_core.errors import VelkinError  # noqa: E402
from velkin_core.kinematics import fk  # noqa: E402
from velkin_core.se3 import inv_transform, rot_to_quat, so3_exp, so3_log  # noqa: E402

AGREEMENT_TOLERANCE = 1e-9  # m and rad: MuJoCo's and velkin's tool poses (both exact to ~1e-15)
_HINGE, _SLIDE = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE


def mujoco_version():
    return mujoco.__version__


class SimModel:
    """A compiled MuJoCo model of ``robot``'s chain and its data (one state), in velkin's chain order and frames.

    ``model``, ``data``: MuJoCo's; ``qpos``, ``qvel``, ``effort`` (actuator forces): views in chain order (the
    model has exactly the chain's joints); ``effort_limits`` (MuJoCo's, from the URDF's efforts: inf where
    unlimited); ``dt`` the time step; ``left_out``: the meshes not on disk that were dropped.
    """

    def __init__(self, robot, urdf=None, urdf_dir=None, physics_rate=1000.0, gravity=GRAVITY, log=None):
        require_inertia(robot)  # a body without mass cannot be simulated: name the links
        self.robot = robot
        self.left_out = []
        self._urdf = self.body_of_link_frame = bool(urdf)
        spec = self._from_urdf(urdf, urdf_dir) if urdf else self._from_chain(robot)
        links = self._link_names()
        for k, link in enumerate(links, start=1):
            body = spec.body(link)
            if body is None:
                raise VelkinError(f"MuJoCo's model of {robot.name!r} has no body {link!r} (a link of velkin's chain)")
            self._add_site(body, f"velkin/{link}", self._link_offset(k))
        self._add_site(spec.body(links[-1]), "velkin/tool", self._link_offset(robot.n) @ robot.tool)
        for name in robot.joint_names:  # the joint servo's actuators (sim_control): integrator activation, gain, bias
            joint = spec.joint(name)
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                                    dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR, gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                                    biastype=mujoco.mjtBias.mjBIAS_AFFINE)
            lo, hi = joint.actfrcrange
            if joint.actfrclimited == mujoco.mjtLimited.mjLIMITED_TRUE or (hi > lo and joint.actfrclimited == mujoco.mjtLimited.mjLIMITED_AUTO):
                act.forcelimited, act.forcerange = mujoco.mjtLimited.mjLIMITED_TRUE, [lo, hi]
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # the actuator limits its own force
            k = robot.joint_names.index(name)
            if math.isfinite(robot.lower[k]) and math.isfinite(robot.upper[k]) and robot.upper[k] > robot.lower[k]:
                act.actlimited, act.actrange = mujoco.mjtLimited.mjLIMITED_TRUE, [robot.lower[k], robot.upper[k]]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        spec.option.timestep = self.dt = 1.0 / physics_rate
        try:
            self.model = spec.compile()
        except ValueError as e:
            raise VelkinError(f"MuJoCo cannot compile the model of {robot.name!r}: {' '.join(str(e).split())}") from None
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.joint_names = tuple(m.joint(i).name for i in range(m.njnt))
        if self.joint_names != tuple(robot.joint_names):
            raise VelkinError(f"MuJoCo's model of {robot.name!r} has joints {list(self.joint_names)}, velkin's chain "
                              f"{list(robot.joint_names)}")
        self.qpos, self.qvel, self.effort = self.data.qpos, self.data.qvel, self.data.actuator_force
        lo, hi = m.actuator_forcerange[:, 0], m.actuator_forcerange[:, 1]
        self.effort_limits = np.where(m.actuator_forcelimited.astype(bool), np.minimum(-lo, hi), np.inf)
        self.tool_site = m.site("velkin/tool").id
        self.link_sites = [m.site(f"velkin/{link}").id for link in self._link_names()]
        self.base_body = m.body(robot.base).id if urdf else 0
        mujoco.mj_kinematics(m, self.data)
        self.base_pose = _pose(self.data.xpos[self.base_body], self.data.xmat[self.base_body])
        self.set_gravity(gravity)
        self._jac = np.zeros((6, m.nv))
        self._twist = np.zeros(6)
        if log and self.left_out:
            log(f"{len(self.left_out)} mesh(es) not on disk left out of the simulation (geometry never acts in it): "
                + ", ".join(sorted(self.left_out)[:5]) + (" ..." if len(self.left_out) > 5 else ""))

    # ------------------------------------------------------------------ building

    def _link_names(self):
        return [j.link for j in self.robot.joints]

    def _link_offset(self, k):
        """Link frame k (1..n) in the MuJoCo body of link k: the body's own frame for a URDF link, B_k for a body
        built at the joint frame."""
        return np.eye(4) if self._urdf else self.robot.joints[k - 1].offset

    @staticmethod
    def _add_site(body, name, T):
        body.add_site(name=name, pos=T[:3, 3], quat=_wxyz(T[:3, :3]))

    def _from_urdf(self, urdf, urdf_dir):
        try:
            spec = mujoco.MjSpec.from_string(urdf)
        except ValueError as e:
            raise VelkinError(f"MuJoCo's URDF compiler refuses the model: {' '.join(str(e).split())}") from None
        spec.compiler.fusestatic = False  # every link stays a body: the tool, the base and the named frames
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE  # the URDF's inertials only
        spec.compiler.discardvisual = True
        self._drop_missing_meshes(spec, urdf_dir)
        self._lock_off_chain_joints(spec)
        return spec

    def _drop_missing_meshes(self, spec, urdf_dir):
        for mesh in list(spec.meshes):
            found = _mesh_path(mesh.file, urdf_dir)
            if found is not None:
                mesh.file = found  # MuJoCo resolves neither package:// nor the URDF's directory
                continue
            self.left_out.append(mesh.file)
            for geom in [g for g in spec.geoms if g.meshname == mesh.name]:
                spec.delete(geom)
            spec.delete(mesh)

    def _lock_off_chain_joints(self, spec):
        """Remove every joint not on the chain; its child body is fixed at the position velkin holds it at."""
        robot = self.robot
        held = dict(zip(robot.branch_joint_names, robot.branches.positions)) if robot.branches is not None else {}
        chain = set(robot.joint_names)
        off = [j for j in spec.joints if j.name not in chain]
        for eq in list(spec.equalities):
            if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 not in chain or eq.name2 not in chain):
                spec.delete(eq)
        for joint in off:
            body, p = joint.parent, held.get(joint.name, 0.0) - joint.ref
            T = _pose(body.pos, None, body.quat)
            axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
            if joint.type == _HINGE:
                at = np.asarray(joint.pos, dtype=float)
                R = so3_exp(axis, p)
                motion = np.eye(4)
                motion[:3, :3], motion[:3, 3] = R, at - R @ at
            elif joint.type == _SLIDE:
                motion = np.eye(4)
                motion[:3, 3] = axis * p
            else:
                motion = np.eye(4)  # a free or ball joint off the chain: at its origin, as velkin holds it
            T = T @ motion
            body.pos, body.quat = T[:3, 3], _wxyz(T[:3, :3])
            spec.delete(joint)

    def _from_chain(self, robot):
        spec = mujoco.MjSpec()
        spec.modelname = robot.name
        spec.compiler.degree = False  # radians, as velkin
        parent, placed = spec.worldbody, np.eye(4)  # placed: the previous link frame in the parent body
        for joint in robot.joints:
            P = placed @ joint.origin
            body = parent.add_body(name=joint.link, pos=P[:3, 3], quat=_wxyz(P[:3, :3]))
            lim = joint.limits
            kwargs = {}
            if math.isfinite(lim.lower) and math.isfinite(lim.upper):
                kwargs.update(limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[lim.lower, lim.upper])
            else:
                kwargs.update(limited=mujoco.mjtLimited.mjLIMITED_FALSE)
            if math.isfinite(lim.effort):
                kwargs.update(actfrclimited=mujoco.mjtLimited.mjLIMITED_TRUE, actfrcrange=[-lim.effort, lim.effort])
            body.add_joint(name=joint.name, type=_HINGE if joint.type == "revolute" else _SLIDE, axis=joint.axis, **kwargs)
            B, inertial = joint.offset, joint.inertial
            body.explicitinertial = True
            body.mass = inertial.mass
            body.ipos = B[:3, :3] @ inertial.com + B[:3, 3]
            I = B[:3, :3] @ inertial.inertia @ B[:3, :3].T
            body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
            parent, placed = body, B
        return spec

    # ------------------------------------------------------------------ state and physics

    def set_gravity(self, gravity):
        """Gravity (m/s^2) given in velkin's base frame."""
        self.model.opt.gravity[:] = self.base_pose[:3, :3] @ np.asarray(gravity, dtype=float)

    def set_rate(self, physics_rate):
        """The time step, 1 / physics_rate (s); ``dt`` holds it (reading it from MuJoCo's options costs ~10 us)."""
        self.model.opt.timestep = self.dt = 1.0 / physics_rate

    @property
    def time(self):
        return float(self.data.time)

    def reset(self, q, qd=None):
        """The arm at q (chain order) with velocity qd (default: at rest), time 0, every force cleared."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q
        self.data.qvel[:] = 0.0 if qd is None else qd
        mujoco.mj_forward(self.model, self.data)

    def forward(self):
        mujoco.mj_forward(self.model, self.data)

    def step(self, steps=1):
        mujoco.mj_step(self.model, self.data, steps)

    def diverged(self):
        """True when MuJoCo has met a non-finite or huge acceleration since the last reset (it then resets itself)."""
        return self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 or not np.isfinite(self.data.qpos).all()

    def snapshot(self):
        d = self.data
        return d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.qfrc_applied.copy(), d.ctrl.copy()

    def restore(self, state):
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.time, d.qpos[:], d.qvel[:], d.act[:], d.qfrc_applied[:], d.ctrl[:] = state
        mujoco.mj_forward(self.model, d)

    def apply_wrench(self, wrench, frame, q):
        """Hold the external wrench [f; n] (N, N m; what the environment exerts on the arm) in the axes of the chain
        frame ``frame``, at its origin, as generalised forces (``qfrc_applied``) for configuration q."""
        self.data.qfrc_applied[:] = 0.0
        if wrench is None:
            return
        k, _ = self.robot.frame(frame)
        if k == 0:
            return  # a frame fixed to the base: the base takes it
        T = self.base_pose @ fk(self.robot, q, frame)
        R = T[:3, :3]
        body = self.model.site_bodyid[self.link_sites[k - 1]]
        mujoco.mj_applyFT(self.model, self.data, R @ wrench[:3], R @ wrench[3:], T[:3, 3].copy(), int(body),
                          self.data.qfrc_applied)

    # ------------------------------------------------------------------ MuJoCo's answers, in velkin's frames

    def _in_base(self, M3):
        return self.base_pose[:3, :3].T @ M3

    def tool_pose(self):
        """MuJoCo's tool pose (4x4) in the base frame, at the state's positions (after forward/step)."""
        d = self.data
        return inv_transform(self.base_pose) @ _pose(d.site_xpos[self.tool_site], d.site_xmat[self.tool_site])

    def tool_twist(self):
        """MuJoCo's tool twist [v; w] (the tool origin's velocity and the angular velocity) in base axes."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.tool_site, self._twist, 0)
        return np.concatenate([self._in_base(self._twist[3:]), self._in_base(self._twist[:3])])

    def jacobian(self, link=None, frame="base"):
        """MuJoCo's Jacobian (6, n) of a chain link's origin (default: the tool) by mj_jacSite, rows [v; w] in base
        axes (``frame="tool"``: in that link's own axes)."""
        site = self.tool_site if link is None else self.link_sites[self._link_names().index(link)]
        J = self._jac
        mujoco.mj_jacSite(self.model, self.data, J[:3], J[3:], site)
        R = self.base_pose[:3, :3] if frame == "base" else self.data.site_xmat[site].reshape(3, 3)
        return np.vstack([R.T @ J[:3], R.T @ J[3:]])

    def body_jacobian(self, link):
        """MuJoCo's Jacobian (6, n) of a chain link body's frame origin by mj_jacBody, rows [v; w] in base axes."""
        J = self._jac
        mujoco.mj_jacBody(self.model, self.data, J[:3], J[3:], self.model.body(link).id)
        return np.vstack([self._in_base(J[:3]), self._in_base(J[3:])])

    def gravity_torques(self, q):
        """MuJoCo's generalised bias forces at q at rest (qfrc_bias with qvel = 0): the torques holding the arm up."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = q
        mujoco.mj_forward(self.model, d)
        return d.qfrc_bias.copy()

    def mass_matrix(self, q):
        """MuJoCo's joint-space inertia matrix at q (mj_fullM)."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = q
        mujoco.mj_forward(self.model, d)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, M)
        return M


def disagreement(sim, robot, configurations):
    """How MuJoCo's model and velkin's differ (a sentence), or None: the chain's joints (names, types, position and
    effort limits) and the tool pose at each configuration (chain order)."""
    m = sim.model
    for i, joint in enumerate(robot.joints):
        kind = "revolute" if m.jnt_type[i] == _HINGE else "prismatic" if m.jnt_type[i] == _SLIDE else "other"
        if kind != joint.type:
            return f"joint {joint.name!r} is {joint.type} in velkin's model, {kind} in MuJoCo's"
        lim = joint.limits
        ours = (lim.lower, lim.upper) if math.isfinite(lim.lower) or math.isfinite(lim.upper) else None
        theirs = tuple(float(x) for x in m.jnt_range[i]) if m.jnt_limited[i] else None
        if (ours is None) != (theirs is None) or (ours and not np.allclose(ours, theirs, rtol=0, atol=1e-12)):
            return (f"joint {joint.name!r}: position limits {_limits_text(ours)} in velkin's model, {_limits_text(theirs)} in "
                    "MuJoCo's (a URDF <limit> without lower/upper is [0, 0] to velkin, as the URDF specification says)")
        if not (sim.effort_limits[i] == lim.effort or abs(sim.effort_limits[i] - lim.effort) <= 1e-12 * lim.effort):
            return f"joint {joint.name!r}: effort limit {lim.effort} in velkin's model, {sim.effort_limits[i]} in MuJoCo's"
    d = mujoco.MjData(m)
    for q in configurations:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        ours = fk(robot, np.asarray(q, dtype=float))
        theirs = inv_transform(sim.base_pose) @ _pose(d.site_xpos[sim.tool_site], d.site_xmat[sim.tool_site])
        dp = float(np.linalg.norm(ours[:3, 3] - theirs[:3, 3]))
        dr = float(np.linalg.norm(so3_log(ours[:3, :3].T @ theirs[:3, :3])))
        if dp > AGREEMENT_TOLERANCE or dr > AGREEMENT_TOLERANCE:
            shown = "[" + ", ".join(f"{x:.4g}" for x in q) + "]"
            return f"the tool pose at q = {shown} differs by {dp:.3g} m and {dr:.3g} rad"
    return None


def check_configurations(robot, initial):
    """Three configurations for the agreement check: zeros clipped into the limits, the start and a third one."""
    zeros = np.clip(np.zeros(robot.n), robot.lower, robot.upper)
    third = np.clip(0.4 * (-1.0) ** np.arange(robot.n) + 0.1 * np.arange(robot.n), robot.lower, robot.upper)
    return [zeros, np.asarray(initial, dtype=float), third]


def _limits_text(limits):
    return "none" if limits is None else f"[{limits[0]:.6g}, {limits[1]:.6g}]"


def _mesh_path(name, urdf_dir):
    """The file of a mesh on disk (absolute, beside the URDF, or package:// through the ament index), or None."""
    if name.startswith("package://"):
        package, _, rest = name[len("package://"):].partition("/")
        try:
            from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        except ImportError:
            return None
        try:
            path = pathlib.Path(get_package_share_directory(package)) / rest
        except (PackageNotFoundError, ValueError):
            return None
    elif name.startswith("file://"):
        path = pathlib.Path(name[len("file://"):])
    else:
        path = pathlib.Path(name)
        if not path.is_absolute():
            if not urdf_dir:
                return None
            path = pathlib.Path(urdf_dir) / path
    return str(path) if path.is_file() else None


def _wxyz(R):
    """MuJoCo's quaternion order [w, x, y, z] of a rotation matrix."""
    return np.roll(rot_to_quat(np.asarray(R, dtype=float)), 1)


def _pose(pos, xmat=None, quat=None):
    T = np.eye(4)
    if quat is not None:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
        T[:3, :3] = R.reshape(3, 3)
    else:
        T[:3, :3] = np.asarray(xmat).reshape(3, 3)
    T[:3, 3] = pos
    return T
