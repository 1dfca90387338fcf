"""A fork server for node processes (test helper): imports the nodes once, then forks one process per request.

Starting a node executable costs ~1 s of imports; forking a process that has them costs milliseconds, which makes
tests that run a hundred node processes affordable. Requests on stdin, one JSON object a line:
``{"module": "velkin_nodes.twist_resolver", "argv": [...], "log": "/path", "env": {...}}``; replies on stdout:
``{"started": pid}`` for each request (in order) and ``{"exited": pid, "status": exit status}`` (negative: the
signal that killed it) for each child. Each child is a fresh node process: it runs ``module.main(argv)`` with
stdout and stderr in ``log`` and exits with its return value, as the console script would. EOF on stdin: the
children still running are killed and the server exits.
"""
import importlib
import json
import os
import select
import signal
import sys
import traceback

MODULES = ["velkin_nodes.jacobian_server", "velkin_nodes.twist_resolver", "velkin_nodes.wrench_to_torque",
           "velkin_nodes.trajectory_generator", "velkin_nodes.bag_recorder"]


def child(request):
    fd = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.environ.update(request.get("env", {}))
    status = 1
    try:
        status = importlib.import_module(request["module"]).main(request["argv"])
    except BaseException:  # noqa: BLE001 - reported in the log, as the interpreter would
        traceback.print_exc()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status if isinstance(status, int) else 1)


def reply(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def main():
    for name in MODULES:
        importlib.import_module(name)
    reply({"ready": os.getpid()})
    children = set()
    buffer = b""
    stdin = sys.stdin.fileno()
    while True:
        readable, _, _ = select.select([stdin], [], [], 0.02)
        if readable:
            chunk = os.read(stdin, 65536)
            if not chunk:
                break
            buffer += chunk
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                pid = os.fork()
                if pid == 0:
                    child(json.loads(line))
                children.add(pid)
                reply({"started": pid})
        for pid in list(children):
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                children.discard(pid)
                reply({"exited": pid, "status": os.waitstatus_to_exitcode(status)})
    for pid in children:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)


if __name__ == "__main__":
    main()
