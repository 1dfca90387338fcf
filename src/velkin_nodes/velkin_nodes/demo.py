"""velkin demo: every node on the built-in UR5e, no hardware, in one process, recorded to a bag.

The arm is sim_arm (MuJoCo: mass, gravity, effort limits, a joint servo) behind ros2_control's topics, as a real
arm would be: twist_resolver in feedback mode sends ``~/velocity_command`` to ``forward_velocity_controller/commands``
and reads the simulated ``joint_states``; for the trajectory the arm switches to the trajectory interface
(trajectory_generator's plan on ``joint_trajectory_controller/joint_trajectory``), for the wrench to holding its
position while the tool is pushed. With ``integrate=True`` the resolver integrates its own commands instead (no
physics), as before sim_arm.

The script (``SCRIPT``): jacobian_server reads the URDF from /robot_description (published latched, as
robot_state_publisher does); twist_resolver is driven by a scripted teleop twist sequence whose wrist rotation
takes theta5 through 0 (the UR wrist singularity); the arm is left to time out; trajectory_generator gets a goal;
wrench_to_torque gets a wrench at the tool (and the simulated tool is pushed back by it: wrench_to_torque
estimates it from the measured efforts); bag_recorder records every topic. Then a summary: commands resolved,
min manipulability, peak |qdot| against the limits, the commanded and the achieved tool twist, torques.
"""

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

UR5E_Q0 = [0.0, -1.2, 1.5, -0.5, 0.35, 0.0]
# (name, seconds, twist [vx vy vz wx wy wz] or None, frame). The wrist phase turns joint 5 at -0.3 rad/s from q0 in
# the tool frame, which carries theta5 from 0.35 through 0 to about -0.4.
SCRIPT = (
    ("approach: tool +x", 1.0, [0.05, 0.0, 0.0, 0.0, 0.0, 0.0], "tool0"),
    ("lift: base +z", 1.0, [0.0, 0.0, 0.04, 0.0, 0.0, 0.0], ""),
    ("through the wrist singularity", 2.5, "wrist", "tool0"),
    ("yaw about the tool axis", 1.0, [0.0, 0.0, 0.0, 0.0, 0.0, 0.4], "tool0"),
    ("release: commands stop, the arm times out", 0.5, None, ""),
)
# The trajectory's goal, where the tool is then pushed: a fixed configuration away from every singularity (σmin 0.17),
# so that wrench_to_torque estimates the push undamped (damping_threshold 0.05). A goal relative to where the teleop
# script ended sat near the wrist singularity (q5 ≈ -0.07, σmin 0.045) on some runs: the damped estimate was 0.5-1.3 N m off.
TRAJECTORY_GOAL = [0.3, -1.0, 1.2, -0.3, 0.65, -0.5]
WRENCH = [0.0, 0.0, 20.0, 0.0, 0.0, 1.0]  # tool frame: the tool pushes 20 N along its z axis and twists 1 N m about it
SETTLE = 0.2  # s (x time_scale) from the start of a teleop phase before its commanded and achieved twists are compared


@dataclass
class Summary:
    twists_sent: int = 0
    commands: list = field(default_factory=list)  # joint_command velocities
    manipulability: list = field(default_factory=list)
    levels: dict = field(default_factory=dict)  # singularity level -> count
    classes: set = field(default_factory=set)
    statuses: dict = field(default_factory=dict)
    efforts: list = field(default_factory=list)
    efforts_under_wrench: list = field(default_factory=list)
    setpoints: int = 0
    plan_duration: float = 0.0
    q5: list = field(default_factory=list)
    tracking: list = field(default_factory=list)  # (commanded twist (base axes), achieved J q_dot) during the script
    estimates: list = field(default_factory=list)  # wrench_to_torque's estimated wrench while the tool is pushed
    simulated: bool = False


def _clear_previous(output):
    """Remove a previous demo bag at output (only a bag: metadata.yaml and .mcap files), refusing anything else."""
    path = Path(output)
    if not path.exists():
        return
    entries = list(path.iterdir()) if path.is_dir() else [path]
    if not path.is_dir() or any(e.is_dir() or not (e.name == "metadata.yaml" or e.suffix == ".mcap") for e in entries):
        from velkin_core.errors import VelkinError

        raise VelkinError(f"--output: {output!r} exists and is not a bag directory; not removing it")
    shutil.rmtree(path)


def run(output="bags/demo", time_scale=1.0, echo=print, domain_id=None, namespace="", integrate=False):
    """Run the demo; returns (Summary, bag topic counts, robot). time_scale shortens (< 1) or stretches the script.

    domain_id: the ROS domain (default: ROS_DOMAIN_ID, else rclpy's default). namespace ("/demo1"): every node and
    topic of the demo in it, /robot_description and /diagnostics included, away from other traffic on the domain.
    integrate: the resolver's own integration instead of sim_arm.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String

    import velkin_core
    from velkin_core.kinematics import jacobian
    from velkin_core.loader import load_robot
    from velkin_msgs_adapters.bag_reader import BagReader
    from velkin_msgs_adapters.geometry import array_to_twist_stamped, array_to_wrench_stamped, wrench_stamped_to_array

    from .bag_recorder import BagRecorder
    from .jacobian_server import JacobianServer
    from .node.executable import make_executor
    from .node.qos import ROBOT_DESCRIPTION_QOS
    from .trajectory_generator import TrajectoryGenerator
    from .twist_resolver import TwistResolver
    from .wrench_to_torque import WrenchToTorque

    _clear_previous(output)
    Path(output).parent.mkdir(parents=True, exist_ok=True)
    robot = load_robot("ur5e")
    urdf = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()
    context = rclpy.Context()
    domain = domain_id if domain_id is not None else os.environ.get("ROS_DOMAIN_ID")
    rclpy.init(context=context, domain_id=int(domain) if domain not in (None, "") else None)
    executor = make_executor(context)
    nodes = []
    s = Summary()

    def topic(name):
        return namespace + name

    # The nodes' global topics follow them into the namespace.
    remaps = [a for name in ("/robot_description", "/diagnostics") for a in ("-r", f"{name}:={topic(name)}")] if namespace else []

    def start(cls, remap=(), **params):
        args = remaps + [a for old, new in remap for a in ("-r", f"{old}:={new}")]
        node = cls(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                   namespace=namespace or None, cli_args=["--ros-args", *args] if args else None)
        executor.add_node(node)
        nodes.append(node)
        return node

    def spin(seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not (until and until()):
            executor.spin_once(timeout_sec=0.005)

    def clock():
        """The script's time: simulated with sim_arm (a loaded machine slows the script down with the physics, so the
        arm moves as scripted), else the wall clock."""
        return arm.sim.time if arm is not None else time.monotonic()

    def run_for(seconds, each=None):
        """Spin for ``seconds`` of the script's time, calling each() every 20 ms of wall time."""
        end, due = clock() + seconds, 0.0
        hang = time.monotonic() + 60.0 + 10.0 * seconds
        while clock() < end and time.monotonic() < hang:
            if each is not None and time.monotonic() >= due:
                each()
                due = time.monotonic() + 0.02
            executor.spin_once(timeout_sec=0.005)

    try:
        driver = rclpy.create_node("velkin_demo", namespace=namespace or None, context=context)
        executor.add_node(driver)
        latched = driver.create_publisher(String, topic("/robot_description"), ROBOT_DESCRIPTION_QOS)
        latched.publish(String(data=urdf))  # as robot_state_publisher does
        recorder = start(BagRecorder, output=str(output), discovery_period=0.1)
        s.simulated = not integrate
        arm = None
        if integrate:
            resolver = start(TwistResolver, robot="ur5e", integrate=True, initial_positions=UR5E_Q0, rate=100.0,
                             publish_velocity_command=True, publish_joint_trajectory=True)
        else:
            from .sim_arm import SimArm

            # joint_states at 100 Hz, as the integrating resolver publishes them: every node in this one process
            # computes on each; the physics runs at 1 kHz.
            arm = start(SimArm, robot="ur5e", initial_positions=UR5E_Q0, command_interface="velocity", publish_rate=100.0)
            resolver = start(TwistResolver, robot="ur5e", rate=100.0, publish_velocity_command=True, publish_joint_trajectory=True,
                             remap=[("~/velocity_command", "forward_velocity_controller/commands")])
        server = start(JacobianServer)  # the model from /robot_description
        start(WrenchToTorque, robot="ur5e", gravity_compensation=True)
        planner = start(TrajectoryGenerator, robot="ur5e", profile="quintic",
                        remap=[("~/joint_trajectory", "joint_trajectory_controller/joint_trajectory")])

        driver.create_subscription(JointState, topic("/twist_resolver/joint_command"), lambda m: s.commands.append(list(m.velocity)), 100)
        commanded = []  # (start of the phase, the twist being sent in base axes), or None between phases
        applying = []

        def on_joint_state(m):
            s.q5.append(m.position[4])
            if commanded and commanded[-1] is not None and len(m.velocity) and clock() - commanded[-1][0] >= SETTLE * time_scale:
                s.tracking.append((commanded[-1][1], jacobian(robot, np.array(m.position)) @ np.array(m.velocity)))

        driver.create_subscription(JointState, topic("/joint_states"), on_joint_state, 1000)
        driver.create_subscription(WrenchStamped, topic("/wrench_to_torque/estimated_wrench"),
                                   lambda m: applying and s.estimates.append(wrench_stamped_to_array(m)[0]), 100)
        driver.create_subscription(Float64, topic("/jacobian_server/manipulability"), lambda m: s.manipulability.append(m.data), 100)

        def on_singularity(m):
            st = m.status[0]
            level = {DiagnosticStatus.OK: "OK", DiagnosticStatus.WARN: "WARN", DiagnosticStatus.ERROR: "ERROR"}.get(st.level, "?")
            s.levels[level] = s.levels.get(level, 0) + 1
            cls = {kv.key: kv.value for kv in st.values}.get("class", "none")
            if cls != "none":
                s.classes.update(c.strip() for c in cls.split(","))

        def on_status(m):
            status = {kv.key: kv.value for kv in m.status[0].values}.get("status", "?")
            s.statuses[status] = s.statuses.get(status, 0) + 1

        driver.create_subscription(DiagnosticArray, topic("/jacobian_server/singularity"), on_singularity, 100)
        driver.create_subscription(DiagnosticArray, topic("/twist_resolver/status"), on_status, 100)
        driver.create_subscription(JointState, topic("/wrench_to_torque/joint_efforts"),
                                   lambda m: (s.efforts_under_wrench if applying else s.efforts).append(list(m.effort)), 100)
        driver.create_subscription(JointState, topic("/trajectory_generator/joint_command"), lambda m: setattr(s, "setpoints", s.setpoints + 1), 100)
        twist_pub = driver.create_publisher(TwistStamped, topic("/twist_resolver/twist_cmd"), 10)
        goal_pub = driver.create_publisher(JointState, topic("/trajectory_generator/goal"), 10)
        wrench_pub = driver.create_publisher(WrenchStamped, topic("/wrench_to_torque/wrench"), 10)

        arm_text = "twist_resolver (integrate)" if integrate else "sim_arm (MuJoCo), twist_resolver (feedback)"
        echo(f"velkin demo: ur5e, no hardware; nodes: {arm_text}, jacobian_server, wrench_to_torque, "
             "trajectory_generator, bag_recorder")
        spin(10.0, until=lambda: server.robot is not None and twist_pub.get_subscription_count() and
             goal_pub.get_subscription_count() and wrench_pub.get_subscription_count() and
             topic("/twist_resolver/twist_cmd") in recorder.subscriptions_by_topic and topic("/joint_states") in recorder.subscriptions_by_topic)
        spin(0.3)
        wrist = jacobian(robot, np.array(UR5E_Q0), frame="tool") @ np.array([0, 0, 0, 0, -0.3, 0])
        for name, seconds, twist, frame in SCRIPT:
            echo(f"  teleop: {name}")
            xi = None if twist is None else (wrist if isinstance(twist, str) else np.array(twist)) / time_scale
            start_phase = clock()

            def send(xi=xi, frame=frame, start_phase=start_phase):
                if xi is not None:
                    twist_pub.publish(array_to_twist_stamped(xi, frame, driver.get_clock().now()))
                    s.twists_sent += 1
                    commanded.append((start_phase, _in_base(robot, resolver.q, xi, frame)))

            run_for(seconds * time_scale, send)
            commanded.append(None)
        if arm is not None:  # controller_manager would switch controllers: the arm follows trajectories now
            arm.set_parameters([Parameter("command_interface", value="trajectory")])
        echo("  trajectory_generator: goal")
        goal = JointState(name=list(robot.joint_names), position=list(TRAJECTORY_GOAL))
        goal_pub.publish(goal)
        spin(10.0, until=lambda: planner.plan is not None)
        s.plan_duration = planner.plan.duration if planner.plan is not None else 0.0
        run_for(s.plan_duration + 0.3)
        spin(s.plan_duration + 10.0, until=lambda: planner.plan is None and s.setpoints)
        echo("  wrench_to_torque: a wrench at the tool" + ("" if arm is None else "; the simulated tool pushed back by it"))
        if arm is not None:
            arm.set_parameters([Parameter("command_interface", value="position")])  # holding where the plan ended
            push_pub = driver.create_publisher(WrenchStamped, topic("/sim_arm/external_wrench"), 10)
        applying.append(True)

        def push():
            wrench_pub.publish(array_to_wrench_stamped(WRENCH, "tool0", driver.get_clock().now()))
            if arm is not None:  # what the tool pushes on pushes back on the tool
                push_pub.publish(array_to_wrench_stamped(-np.array(WRENCH), "tool0", driver.get_clock().now()))

        run_for(0.5, push)
        applying.clear()
        run_for(0.3)
        recorder.close()
    finally:
        for node in nodes:
            node.close()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        context.try_shutdown()
    with BagReader(output) as reader:
        topics = {name: info.count for name, info in reader.topics.items()}
    return s, topics, robot


def _in_base(robot, q, xi, frame):
    """A twist commanded in ``frame`` ("" = base) in base axes, at configuration q."""
    from velkin_core.kinematics import fk

    if not frame or frame == robot.base:
        return np.array(xi)
    R = fk(robot, np.array(q), frame)[:3, :3]
    return np.concatenate([R @ xi[:3], R @ xi[3:]])


def print_summary(s, topics, robot, output, echo=print):
    v = np.abs(np.array(s.commands)) if s.commands else np.zeros((1, robot.n))
    ratio = v.max(axis=0) / robot.velocity_limits
    j = int(np.argmax(ratio))
    echo("")
    echo("summary")
    echo(f"  twists sent {s.twists_sent}; joint commands resolved {len(s.commands)} "
         f"(statuses seen: {', '.join(f'{k} {v}' for k, v in sorted(s.statuses.items()))})")
    if s.q5:
        echo(f"  wrist joint theta5 went from {max(s.q5):+.3f} to {min(s.q5):+.3f} rad (through the singularity at 0)")
    if s.manipulability:
        echo(f"  manipulability: min {min(s.manipulability):.4g}, max {max(s.manipulability):.4g}; singularity levels "
             + ", ".join(f"{k} {n}" for k, n in sorted(s.levels.items())) + f"; classes {', '.join(sorted(s.classes)) or 'none'}")
    echo(f"  peak |qdot| {v.max():.3f} rad/s = {ratio[j]:.0%} of the {robot.velocity_limits[j]:.3f} rad/s limit ({robot.joint_names[j]}); "
         f"all joints within limits: {bool(np.all(v <= robot.velocity_limits * (1 + 1e-9)))}")
    if s.tracking:
        wanted = np.array([c for c, _ in s.tracking])
        got = np.array([a for _, a in s.tracking])
        error = np.linalg.norm(got - wanted, axis=1) / np.maximum(np.linalg.norm(wanted, axis=1), 1e-9)
        echo(f"  tool twist, commanded vs achieved ({'the simulated arm' if s.simulated else 'integrated'} joint states, "
             f"{len(error)} samples, {SETTLE:g} s into each phase on): median error {np.median(error):.1%}, "
             f"90th percentile {np.percentile(error, 90):.1%}, max {error.max():.1%}")
    echo(f"  trajectory: a {s.plan_duration:.2f} s quintic plan, {s.setpoints} setpoints streamed")
    if s.efforts:
        g = np.array(s.efforts[-1])
        echo("  gravity torques g(q) [N m]: " + ", ".join(f"{x:+.2f}" for x in g))
    if s.efforts_under_wrench:
        t = np.array(s.efforts_under_wrench[-1])
        share = np.abs(t) / robot.effort_limits
        echo("  with the wrench (20 N along the tool z axis, 1 N m about it) [N m]: " + ", ".join(f"{x:+.2f}" for x in t)
             + f"; peak {share.max():.0%} of its effort limit")
    if s.estimates:
        echo("  the simulated tool pushed back: wrench_to_torque's estimate from the measured efforts [N, N m]: "
             + ", ".join(f"{x:+.2f}" for x in s.estimates[-1]))
    total = sum(topics.values())
    echo(f"  bag {output}: {total} messages on {len(topics)} topics")
    for name, count in sorted(topics.items()):
        if count:
            echo(f"    {name:45s} {count:6d}")
