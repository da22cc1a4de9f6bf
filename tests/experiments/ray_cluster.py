"""A two-node Ray cluster on this machine for the tests: ``ray start --head`` and a second ``ray
start --address`` with its own temporary folder, every port chosen free (the machine is shared:
no default port, no ``ray stop``, which would stop every Ray on the machine). The processes are
found by their temporary folder (it is in their command lines) and ended by PID."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

RAY = Path(sys.executable).with_name("ray")
SRC = Path(__file__).resolve().parents[2] / "src"


def free_ports(count: int) -> list[int]:
    """``count`` distinct ports free now (bound to 0, then released)."""
    sockets, ports = [], []
    for _ in range(count):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        sockets.append(s)
        ports.append(s.getsockname()[1])
    for s in sockets:
        s.close()
    return ports


def environment() -> dict[str, str]:
    """The nodes' environment: this worktree's package first, one thread per worker."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    return env


def _node_ports(worker_range: tuple[int, int]) -> list[str]:
    manager, objects, agent, agent_grpc, metrics, runtime_env = free_ports(6)
    return ["--node-manager-port", str(manager), "--object-manager-port", str(objects),
            "--dashboard-agent-listen-port", str(agent), "--dashboard-agent-grpc-port", str(agent_grpc),
            "--metrics-export-port", str(metrics), "--runtime-env-agent-port", str(runtime_env),
            "--min-worker-port", str(worker_range[0]), "--max-worker-port", str(worker_range[1])]


def processes_under(folder: Path) -> list[tuple[int, list[str]]]:
    """(PID, command line) of every process whose command line names ``folder``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            words = Path(f"/proc/{entry}/cmdline").read_bytes().decode(errors="replace").split("\0")
        except OSError:
            continue
        if str(folder) in " ".join(words):
            found.append((int(entry), words))
    return found


@dataclass
class Cluster:
    """A head node and one worker node, each with ``cpus`` CPUs (``nodes=1``: the head only)."""

    root: Path
    cpus: int = 1
    address: str = ""
    nodes: int = 2
    head_dir: Path = field(init=False)
    worker_dir: Path = field(init=False)

    def __post_init__(self) -> None:
        # short folders: Ray's socket paths must stay under 107 characters
        self.head_dir = Path(f"/tmp/rh{os.getpid()}{id(self) % 10000}")
        self.worker_dir = Path(f"/tmp/rw{os.getpid()}{id(self) % 10000}")

    def start(self) -> Cluster:
        port, low = free_ports(2)
        low = 20000 + (low % 20000)
        env = environment()
        common = ["--num-cpus", str(self.cpus), "--disable-usage-stats", "--node-ip-address", "127.0.0.1"]
        subprocess.run([str(RAY), "start", "--head", "--port", str(port), "--include-dashboard", "false",
                        "--temp-dir", str(self.head_dir), *common, *_node_ports((low, low + 99))],
                       check=True, env=env, capture_output=True, timeout=180)
        self.address = f"127.0.0.1:{port}"
        if self.nodes > 1:
            subprocess.run([str(RAY), "start", "--address", self.address, "--temp-dir", str(self.worker_dir), *common,
                            *_node_ports((low + 100, low + 199))], check=True, env=env, capture_output=True, timeout=180)
        self.wait_for_nodes(self.nodes)
        return self

    def alive_nodes(self) -> int:
        script = ("import ray; ray.init(address=%r, log_to_driver=False); "
                  "print('alive nodes:', sum(1 for n in ray.nodes() if n['Alive']))" % self.address)
        done = subprocess.run([sys.executable, "-c", script], env=environment(), capture_output=True, text=True, timeout=120)
        # Ray prints its own lines too (e.g. "raylet has lagging heartbeats"), even after ours
        counts = [line.split(":", 1)[1] for line in done.stdout.splitlines() if line.startswith("alive nodes:")]
        return int(counts[-1]) if done.returncode == 0 and counts else 0

    def wait_for_nodes(self, count: int, timeout: float = 120) -> None:
        deadline = time.monotonic() + timeout
        while self.alive_nodes() < count:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the Ray cluster at {self.address} did not reach {count} nodes")
            time.sleep(1)

    def kill_worker_raylet(self) -> list[int]:
        """SIGKILL the worker node's raylet; returns the PIDs killed."""
        killed = []
        for pid, words in processes_under(self.worker_dir):
            if words and words[0].endswith("raylet/raylet"):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
        return killed

    def stop(self) -> None:
        """End every process of both nodes (found by their folders), by PID."""
        for folder in (self.worker_dir, self.head_dir):
            for pid, _ in processes_under(folder):
                if pid != os.getpid():
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
        time.sleep(1)
