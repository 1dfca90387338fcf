"""Fleet analysis: `velkin analyze` over many bags as one Dask job, on this machine or on a cluster.

One task per bag (``analyse_for_fleet``) runs the single-bag analysis (bag.analyse_bag,
streaming the bag chunk by chunk with bounded memory) on a worker and sends back a small summary: the
row of the fleet table, the bag's 20 lowest-σmin near-singular events, a histogram of σmin over its samples
in the fixed bins ``fleet_rows.SIGMA_BINS`` and, with --out, the bytes of its report files (written by the client as they
arrive, so the workers need no shared file system for them). Samples never leave the worker. A bag that cannot be analysed comes back as {"path", "error"}; a worker that dies has its tasks
rerun on the others by the Dask scheduler (up to ``distributed.scheduler.allowed-failures`` deaths per task).

``--workers N`` starts a LocalCluster of N single-threaded worker processes bound to 127.0.0.1 (its HTTP
servers, the dashboard among them, on 127.0.0.1 with ports the system picks); ``--scheduler ADDRESS`` connects to a running cluster, whose workers must import velkin and read the
bags at the same paths. A ``tls://`` scheduler is reached with Dask's own TLS security (mutual: the cluster checks
this client's certificate, the client the cluster's), from ``--tls-ca-file/--tls-cert/--tls-key`` as ``dask
scheduler`` and ``dask worker`` take them, else from Dask's ``distributed.comm.tls`` configuration.

Dask's nanny starts worker processes with MALLOC_TRIM_THRESHOLD_=65536 (``distributed.nanny.pre-spawn-environ``).
Setting it turns off glibc's dynamic mmap threshold, so every large numpy temporary is mapped and unmapped
again: the analysis then runs 1.7x slower (measured on a 100,000-message bag). ``UNTRIMMED`` removes it for the
LocalCluster's workers; the README gives the same setting for `dask worker`.
"""

import logging
import os
import pathlib
import sys
import tempfile
import time
import uuid
from contextlib import contextmanager

import dask.config
from distributed import Client, LocalCluster, as_completed
from distributed.security import Security

from velkin_core.errors import VelkinError

from ..json_output import print_json
from . import fleet_report
from .bag import analyse_bag
from .fleet_rows import SigmaHistogram, bag_row
from .report import write_report

CONNECT_TIMEOUT = 10.0  # s to reach a --scheduler
UNTRIMMED = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}  # see the module docstring


def one_line(error):
    """An exception as one line: VelkinError messages as they are, others prefixed with their type."""
    text = str(error) if isinstance(error, VelkinError) else f"{type(error).__name__}: {error}"
    return " ".join(text.split())


def analyse_for_fleet(path, robot, options, with_report):
    """The task of one bag, on a worker: bag_row(...) (plus ``report_files`` {name: bytes} of its report.md and
    plots with ``with_report``), or {"path": path, "error": one line} when the bag cannot be analysed."""
    try:
        histogram = SigmaHistogram()
        summary, info, robot = analyse_bag(path, robot, options, on_metrics=histogram.add_metrics)
        row = bag_row(path, summary, info, histogram)
        if with_report:
            with tempfile.TemporaryDirectory(prefix="velkin-report-") as tmp:
                files = write_report(tmp, summary, robot, info)
                row["report_files"] = {os.path.basename(f): pathlib.Path(f).read_bytes() for f in files}
        return row
    except Exception as e:  # one bad bag is reported, never the end of the job
        return {"path": path, "error": one_line(e)}


def bag_bytes(path):
    """Size of a bag on disk: the file, or the .mcap files of the directory (0 when missing)."""
    if os.path.isfile(path):
        return os.path.getsize(path)
    if os.path.isdir(path):
        return sum(e.stat().st_size for e in os.scandir(path) if e.is_file() and e.name.endswith(".mcap"))
    return 0


class FleetProgress:
    """One line on stderr over bags and bytes, drawn only when stderr is a terminal."""

    def __init__(self, bags, total_bytes, enabled):
        self.bags, self.total = bags, total_bytes
        self.enabled = enabled and sys.stderr.isatty()
        self.done = self.done_bytes = self.failed = 0
        self.t0 = time.perf_counter()

    def advance(self, nbytes, failed):
        self.done += 1
        self.done_bytes += nbytes
        self.failed += bool(failed)
        if not self.enabled:
            return
        frac = self.done_bytes / self.total if self.total else self.done / self.bags
        rate = self.done_bytes / 1e6 / max(time.perf_counter() - self.t0, 1e-9)
        bar = "#" * int(30 * min(frac, 1.0))
        failed = f", {self.failed} failed" if self.failed else ""
        sys.stderr.write(
            f"\ranalyze [{bar:<30}] {self.done}/{self.bags} bags, {self.done_bytes / 1e6:.1f}/{self.total / 1e6:.1f} MB, "
            f"{rate:.1f} MB/s{failed}"
        )
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def cluster_security(scheduler, ca_file=None, cert=None, key=None):
    """The Dask Security for reaching ``scheduler``: None for tcp://, for tls:// the given PEM files (key defaults to
    the cert file, as in Dask) or else Dask's distributed.comm.tls configuration. Raises VelkinError naming the option
    when a file is missing or the options do not fit the address."""
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    tls = bool(scheduler) and scheduler.startswith("tls://")
    if not tls:
        if any(given.values()):
            option = next(name for name, value in given.items() if value)
            raise VelkinError(f"{option}: goes with --scheduler tls://ADDRESS, got --scheduler {scheduler!r}")
        return None
    for option, path in given.items():
        if path and not os.path.isfile(path):
            raise VelkinError(f"{option}: no such file {path!r} (expected a PEM file)")
    if any(given.values()):
        if not (ca_file and cert):
            raise VelkinError("--tls-ca-file and --tls-cert: both are needed for a tls:// scheduler (and --tls-key "
                              f"unless the key is in the certificate file), got {', '.join(n for n, v in given.items() if v)}")
        return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
    security = Security()  # Dask's distributed.comm.tls configuration
    if not (security.tls_ca_file and security.tls_client_cert):
        raise VelkinError(f"--scheduler {scheduler}: a tls:// cluster needs this client's certificates: --tls-ca-file, "
                          "--tls-cert, --tls-key (or Dask's distributed.comm.tls configuration)")
    return security


@contextmanager
def fleet_client(workers=None, scheduler=None, security=None):
    """A dask.distributed Client: connected to ``scheduler`` (with ``security``, see cluster_security), else to a new
    LocalCluster of ``workers`` processes (default: the number of cores), single-threaded, everything on 127.0.0.1.
    Both are closed on exit."""
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT, security=security)
        except (OSError, ValueError, TypeError) as e:
            raise VelkinError(f"--scheduler: cannot connect to {scheduler!r}: {e}") from None
        with client:
            yield client
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise VelkinError(f"--workers: expected a positive number of worker processes, got {n}")
    with dask.config.set(UNTRIMMED):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",  # None would still bind the scheduler's HTTP server to port 8787
            silence_logs=logging.CRITICAL,  # a bag's failure is its row; Dask's shutdown races (CommClosedError) are not news
        )
    with cluster, Client(cluster) as client:
        yield client


def analyse_fleet(paths, robot, options, client, report_dir=None, progress=None):
    """Rows (bag_row or error) of every bag in ``paths``, in that order, analysed on ``client``'s cluster.
    ``robot``: one Robot for every bag, or None for each bag's recorded description. ``report_dir``: each bag's
    report is written there as soon as its row arrives (fleet_report.write_bag_report), so the client never holds
    more than one bag's report files."""
    sizes = [bag_bytes(p) for p in paths]
    job = uuid.uuid4().hex[:8]
    futures = [
        client.submit(analyse_for_fleet, p, robot, options, report_dir is not None, key=f"velkin-analyze-{job}-{k}", pure=False)
        for k, p in enumerate(paths)
    ]
    index = {f.key: k for k, f in enumerate(futures)}
    rows = [None] * len(paths)
    for future in as_completed(futures):
        k = index[future.key]
        try:
            rows[k] = future.result()
        except Exception as e:  # e.g. KilledWorker: the task killed every worker it ran on
            rows[k] = {"path": paths[k], "error": f"the task failed on the cluster: {one_line(e)}"}
        future.release()  # the workers drop the result
        futures[k] = None
        rows[k]["bytes"] = sizes[k]
        if report_dir is not None and "report_files" in rows[k]:
            fleet_report.write_bag_report(report_dir, k, rows[k])
        if progress is not None:
            progress.advance(sizes[k], "error" in rows[k])
    return rows


def run_fleet(paths, robot, options, args):
    """`velkin analyze` with several bags: the job on Dask, then the table, --json or --out. Exit status 1 when a bag
    failed."""
    security = cluster_security(args.scheduler, args.tls_ca_file, args.tls_cert, args.tls_key)
    progress = FleetProgress(len(paths), sum(bag_bytes(p) for p in paths), not args.quiet)
    try:
        with fleet_client(args.workers, args.scheduler, security) as client:
            rows = analyse_fleet(paths, robot, options, client, report_dir=args.out, progress=progress)
    finally:
        progress.close()
    result = fleet_report.fleet_result(rows, options.sigma_threshold)
    if args.out:
        result["report_files"] = fleet_report.write_fleet(args.out, result)
    if args.json:
        print_json(result)
    else:
        print(fleet_report.fleet_table(result))
        if args.out:
            print(f"report: {os.path.join(args.out, 'fleet.md')}")
    return 1 if result["totals"]["failed"] else 0
