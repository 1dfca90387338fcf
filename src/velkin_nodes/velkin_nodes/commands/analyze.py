"""velkin analyze: singularities, conditioning, limits, spikes, gaps and torques of a recorded arm.

The options, and the choice between one bag and a fleet: the BAG arguments are expanded into bag paths
(analysis.bag_paths: directories and globs); one bag is analysed in this process (analysis.single), several
run as one fleet job on Dask (analysis.fleet, imported only then). The analysis itself is the library
velkin_nodes.analysis.
"""

import gc
import sys

from velkin_core.conventions import RECORDING_LIMIT_MARGIN, RECORDING_SIGMA_THRESHOLD

from .options import add_robot_options


def add_parser(sub):
    p = sub.add_parser(
        "analyze",
        help="analyse a recorded bag: singularities, conditioning, limits, spikes, gaps, torques; report and plots",
        description="Analyse the sensor_msgs/JointState topic of a bag (a rosbag2 directory or one .mcap from any writer): "
        "tool pose, manipulability, sigma_min, condition number and singularity class per sample; joint velocities "
        "(from the messages or differentiated) and accelerations; tool twist; distance to the joint limits; torques "
        "J^T F where a geometry_msgs/WrenchStamped topic exists. Events: near-singular intervals, limit approaches, "
        "velocity/acceleration spikes, timestamp gaps. Times are seconds from the first JointState's header stamp.",
        epilog="Examples: velkin analyze bags/demo --robot ur5e --out report/ ; velkin analyze run.mcap --robot arm.urdf --json ; "
        "velkin analyze 'recordings/**/*.mcap' --workers 2 --out fleet/ ; velkin analyze recordings/ --scheduler tcp://10.0.0.5:8786 ; velkin analyze recordings/ --scheduler tls://10.0.0.5:8786 --tls-ca-file ca.pem --tls-cert me.pem --tls-key me.key. "
        "Without --robot each bag's recorded /robot_description (std_msgs/String) is the model. "
        "Exit status: 0, 1 when a bag of a fleet job failed (its row says why), 2 on bad input.",
    )
    p.add_argument(
        "bags",
        nargs="+",
        metavar="BAG",
        help="a bag directory, a .mcap file, a directory holding many (searched recursively) or a glob; "
        "several bags run as one fleet job on Dask",
    )
    add_robot_options(p, required=False, otherwise="; default: the URDF each bag recorded on /robot_description")
    p.add_argument("--joint-topic", metavar="TOPIC", help="the JointState topic (needed when the bag has several)")
    p.add_argument(
        "--wrench-topic", metavar="TOPIC", help="a WrenchStamped topic for J^T F (default: the bag's only one)"
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write DIR/report.md and PNG plots; several bags: DIR/fleet.md, fleet.json, fleet plots and each bag's "
        "report in DIR/bags/NNN_NAME/",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary (or the fleet table)")
    p.add_argument(
        "--sigma-threshold",
        type=float,
        default=RECORDING_SIGMA_THRESHOLD,
        metavar="S",
        help="near-singular when the smallest singular value of J is below S (default: %(default)s)",
    )
    p.add_argument(
        "--limit-margin",
        type=float,
        default=RECORDING_LIMIT_MARGIN,
        metavar="F",
        help="limit approach: within F x range of a position limit or above (1 - F) x the velocity limit (default: %(default)s)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    fleet = p.add_argument_group("fleet (several bags, on Dask)")
    fleet.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="start a local Dask cluster of N worker processes (default: the number of cores)",
    )
    fleet.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (`dask scheduler`, `dask worker ADDRESS`); "
        "tls://ADDRESS for a secured one",
    )
    tls = p.add_argument_group(
        "TLS (a --scheduler tls://ADDRESS cluster)",
        "The same files and flags as `dask scheduler` and `dask worker` take. Without them, Dask's own configuration "
        "applies (distributed.comm.tls.ca-file, .client.cert, .client.key).",
    )
    tls.add_argument("--tls-ca-file", metavar="PEM", help="the certificate authority that signed the cluster's certificates")
    tls.add_argument("--tls-cert", metavar="PEM", help="this client's certificate (signed by that authority)")
    tls.add_argument("--tls-key", metavar="PEM", help="this client's private key (may be in the --tls-cert file)")
    p.set_defaults(run=run)


def run(args):
    """One bag: analysed in this process (run_single); several: one fleet job on Dask (run_fleet). The exit status.
    The analysis is imported here, not with the options: `velkin analyze --help` loads none of it."""
    from ..analysis.bag import BagOptions
    from ..analysis.bag_paths import expand_bag_arguments
    from ..analysis.single import run_single
    from .common import robot_from_args

    paths = expand_bag_arguments(args.bags)
    robot = robot_from_args(args) if args.robot else None
    options = BagOptions.from_args(args)
    if len(paths) > 1:
        from ..analysis.fleet import run_fleet

        gc.enable()  # off while one bag is analysed (cli.UNCOLLECTED); Dask's client makes cyclic garbage
        return run_fleet(paths, robot, options, args)
    if args.workers is not None or args.scheduler or args.tls_ca_file or args.tls_cert or args.tls_key:
        print("velkin analyze: note: one bag is analysed in this process; --workers/--scheduler/--tls-* unused", file=sys.stderr)
    args.nothing_to_close = True  # the report and plots are closed files; a fleet's Dask cluster, though, closes at exit
    return run_single(paths[0], robot, options, args)
