"""The one harness of bench/: the trees measured (this checkout, and a baseline revision built in a
worktree of its own with its own venv), whole commands timed as a user runs them, A against B pair
by pair, and the statistics every subject reports (min / median / max of each side and of the
ratio A/B of each pair).

Every figure is the time of a whole process (``os.wait4``: wall time, and the CPU time of the
process and every descendant it reaped), started from the tree's own venv as a shell would start
it. Nothing here imports the measured code: a subject names commands, the harness runs them.
"""

from __future__ import annotations

import contextlib
import os
import platform
import shutil
import signal
import statistics
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
# Set in a Python the ROS wheels' bootstrapper has re-executed; a user's shell does not have it.
ROS_GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"
BUILD_TIMEOUT_S = 1800.0


class BenchError(Exception):
    """A measurement that cannot be made (a tree that does not build, a command that fails)."""


# --------------------------------------------------------------------------------------------
# Trees


@dataclass
class Tree:
    """A source tree with its venv: ``label`` is "A" (this checkout) or "B" (the baseline)."""

    label: str
    root: Path
    commit: str

    @property
    def cli(self) -> Path:
        return self.root / ".venv" / "bin" / "gimbal-ws"

    @property
    def python(self) -> Path:
        return self.root / ".venv" / "bin" / "python"

    def env(self, extra: dict[str, str] | None = None) -> dict[str, str]:
        """A user's shell with the tree's venv activated: no bootstrapper guard, bytecode kept."""
        env = {k: v for k, v in os.environ.items() if k not in (ROS_GUARD, "PYTHONDONTWRITEBYTECODE")}
        for key in ("PYTHONPATH", "VIRTUAL_ENV", "AMENT_PREFIX_PATH"):
            env.pop(key, None)
        env["VIRTUAL_ENV"] = str(self.root / ".venv")
        env["PATH"] = os.pathsep.join([str(self.cli.parent), env.get("PATH", "")])
        env.update(extra or {})
        return env

    def describe(self) -> dict[str, str]:
        return {"label": self.label, "commit": self.commit}


# The venv's layers (the Makefile's stamps), widest first: every .pth file a layer installs runs in
# every Python process, so the baseline is built to the same layer as this tree's venv.
LAYERS = (
    (".gimbal-setup-stamp", "setup"),
    (".gimbal-test-stamp", "setup-test"),
    (".gimbal-run-stamp", "setup-run"),
)


def venv_layer(root: Path) -> str | None:
    """The make target whose stamp the tree's venv carries (the widest), or None."""
    return next((target for stamp, target in LAYERS if (root / ".venv" / stamp).exists()), None)


def git(*args: str, cwd: Path = ROOT) -> str:
    proc = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchError(f"git {' '.join(args)}: {proc.stderr.strip()}")
    return proc.stdout.strip()


def this_tree() -> Tree:
    """This checkout, measured as it is (``+dirty`` when it has uncommitted changes)."""
    commit = git("rev-parse", "HEAD")
    if git("status", "--porcelain", "--untracked-files=no"):
        commit += "+dirty"
    if not (ROOT / ".venv" / "bin" / "gimbal-ws").exists():
        raise BenchError(f"{ROOT / '.venv'} has no gimbal-ws: run `make setup` first")
    return Tree("A", ROOT, commit)


def default_cache() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "gimbal_ws" / "bench"


def baseline_tree(
    rev: str, layer: str, directory: Path | None = None, log: Callable[[str], None] = print
) -> Tree:
    """The baseline revision as a tree with its own venv: ``directory`` (default: a worktree in the
    user's cache, one per commit) is reused when it holds that commit and a venv of ``layer`` (the
    make target: setup-run, setup-test or setup), and built otherwise (``git worktree add
    --detach``, then the revision's own ``make LAYER``)."""
    sha = git("rev-parse", "--verify", f"{rev}^{{commit}}")
    where = directory or default_cache() / sha[:12]
    if (where / ".git").exists():
        head = git("rev-parse", "HEAD", cwd=where)
        if head != sha:
            raise BenchError(f"{where} holds {head[:12]}, not {rev} ({sha[:12]}): pass another directory")
    else:
        if where.exists() and any(where.iterdir()):
            raise BenchError(f"{where} exists and is no worktree of {rev}: remove it or pass another")
        where.parent.mkdir(parents=True, exist_ok=True)
        git("worktree", "prune")
        log(f"baseline {rev}: git worktree add {where}")
        git("worktree", "add", "--detach", str(where), sha)
    tree = Tree("B", where, sha)
    stamp = where / ".venv" / dict((t, st) for st, t in LAYERS)[layer]
    if not (stamp.exists() and tree.cli.exists()):
        log(f"baseline {rev}: make {layer} in {where} (its own venv; a few minutes)")
        build_log = where / "bench-setup.log"
        with build_log.open("w") as out:
            proc = subprocess.run(
                ["make", "-C", str(where), layer],
                stdout=out,
                stderr=subprocess.STDOUT,
                env=tree.env(),
                timeout=BUILD_TIMEOUT_S,
            )
        if proc.returncode != 0:
            raise BenchError(f"baseline {rev} did not build: see {build_log}")
    return tree


# --------------------------------------------------------------------------------------------
# One timed process


@dataclass
class Sample:
    wall_s: float
    cpu_s: float  # user + system of the process and the descendants it reaped
    max_rss_mib: float  # the largest single process (ru_maxrss of the process or a descendant)
    code: int
    tree_rss_mib: float | None = None  # the largest sum of RSS over the command's session (sampled)
    stdout: str = field(repr=False, default="")
    stderr: str = field(repr=False, default="")

    def as_json(self) -> dict[str, float | int]:
        out: dict[str, float | int] = {
            "wall_s": self.wall_s,
            "cpu_s": self.cpu_s,
            "max_rss_mib": self.max_rss_mib,
            "code": self.code,
        }
        if self.tree_rss_mib is not None:
            out["tree_rss_mib"] = self.tree_rss_mib
        return out


def run_timed(
    argv: list[str], env: dict[str, str], cwd: Path, timeout: float, tree_rss: bool = False
) -> Sample:
    """Run one command to its end: wall time, CPU time of its whole process tree (os.wait4);
    ``tree_rss``: also the largest resident memory of the whole tree at once (``session_rss_mib``
    every 0.1 s: a worker pool's processes are not all reaped by the command, and ru_maxrss is the
    largest single process)."""
    with (
        open(os.devnull, "rb") as stdin,
        _spool() as out,
        _spool() as err,
    ):
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            argv, env=env, cwd=cwd, stdin=stdin, stdout=out, stderr=err, start_new_session=True
        )
        deadline = t0 + timeout
        peak, next_sample = 0.0, t0
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if tree_rss and time.perf_counter() >= next_sample:
                peak, next_sample = max(peak, session_rss_mib(proc.pid)), time.perf_counter() + 0.1
            if time.perf_counter() > deadline:
                _kill_group(proc.pid)
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.005)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read().decode(errors="replace"), err.read().decode(errors="replace")
    code = proc.returncode if wall <= timeout else -999
    cpu = usage.ru_utime + usage.ru_stime
    return Sample(wall, cpu, usage.ru_maxrss / 1024, code, peak if tree_rss else None, stdout, stderr)


def session_rss_mib(sid: int) -> float:
    """The resident memory (MiB) of every process of session ``sid`` now, summed (pages shared
    between forked processes counted in each: an upper bound)."""
    page = os.sysconf("SC_PAGE_SIZE")
    total = 0
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        with contextlib.suppress(OSError, ValueError, IndexError):
            stat = Path(entry.path, "stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[3]) == sid:  # field 6, after the name
                total += int(Path(entry.path, "statm").read_text().split()[1]) * page
    return total / 2**20


@contextlib.contextmanager
def _spool() -> Iterator[Any]:
    import tempfile

    with tempfile.TemporaryFile() as f:
        yield f


def _kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


# --------------------------------------------------------------------------------------------
# Cases, sessions and pairs


Argv = Callable[[Tree, Path], list[str]]  # (tree, a fresh scratch directory) -> the command


@dataclass
class Case:
    """One command measured in each tree: ``argv(tree, scratch)`` builds it; ``figures(stdout)``
    reads figures the command itself prints (a run's step RTF), paired like the times."""

    name: str
    what: str
    argv: Argv
    timeout_s: float = 600.0
    figures: Callable[[str], dict[str, float]] | None = None
    tree_rss: bool = False  # also the whole process tree's resident memory (Sample.tree_rss_mib)
    ok_codes: tuple[int, ...] = (0,)  # the exit statuses of a completed command (budget: 1, a failed axis)
    # check(tree, scratch): a check of this checkout's output after each of its pairs, untimed (a
    # line for the log; BenchError when the output is wrong)
    check: Callable[[Tree, Path], str] | None = None


Derived = Callable[[dict[str, Sample]], dict[str, dict[str, float]]]


@dataclass
class Group:
    """Cases that share a per-tree session: ``session(tree, scratch)`` is entered around each
    tree's turn of every round (a running graph for the verbs) and yields extra environment;
    ``prepare(tree, scratch)`` runs once per tree, untimed, before the first round (a recording to
    read); ``derived({case name: sample})`` gives figures of one tree's round from several of its
    cases ({case name: {figure: value}}: a composed step's CPU time from a long and a short run),
    paired like the times."""

    cases: list[Case]
    session: Callable[[Tree, Path], contextlib.AbstractContextManager[dict[str, str]]] | None = None
    prepare: Callable[[Tree, Path], None] | None = None
    derived: Derived | None = None


def spread(values: list[float]) -> dict[str, float]:
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


def pair_stats(a: list[float], b: list[float]) -> dict[str, Any]:
    """Each side's min/median/max, and the ratio A/B of each pair (same round) with its spread."""
    out: dict[str, Any] = {"A": spread(a)}
    if b:
        ratios = [x / y for x, y in zip(a, b, strict=True) if y]
        out["B"] = spread(b)
        if ratios:
            out["A/B"] = spread(ratios)
    return out


@dataclass
class Settings:
    pairs: int
    warmup: int
    scratch: Path
    log: Callable[[str], None] = print


def measure_group(group: Group, trees: list[Tree], s: Settings) -> dict[str, Any]:
    """Warm-up runs, then ``s.pairs`` rounds; in each round every tree runs every case, the order of
    the trees swapped each round (A B, B A, ...) so that a drift of the machine's speed falls on
    both alike. Returns {case name: result}."""
    env_of: dict[str, dict[str, str]] = {}
    samples: dict[str, dict[str, list[Sample]]] = {c.name: {t.label: [] for t in trees} for c in group.cases}
    derived: dict[str, dict[str, list[dict[str, float]]]] = {}  # case: tree: each round's figures
    for tree in trees:
        if group.prepare is not None:
            group.prepare(tree, _scratch(s, f"prepare-{tree.label}"))
    rounds = [("warmup", i) for i in range(s.warmup)] + [("pair", i) for i in range(s.pairs)]
    for kind, i in rounds:
        order = trees if i % 2 == 0 else trees[::-1]
        for tree in order:
            session = group.session(tree, _scratch(s, f"session-{tree.label}")) if group.session else None
            with session if session is not None else contextlib.nullcontext({}) as extra:
                env_of[tree.label] = tree.env(extra)
                for case in group.cases:
                    scratch = _scratch(s, f"{case.name}-{tree.label}-{kind}{i}")
                    sample = run_timed(
                        case.argv(tree, scratch), env_of[tree.label], tree.root, case.timeout_s,
                        case.tree_rss,
                    )  # fmt: skip
                    if sample.code not in case.ok_codes:
                        tail = (sample.stderr or sample.stdout)[-1500:]
                        raise BenchError(f"{case.name} ({tree.label}) exited {sample.code}: {tail}")
                    checked = case.check is not None and tree.label == "A" and kind == "pair"
                    note = case.check(tree, scratch) if checked and case.check is not None else None
                    shutil.rmtree(scratch, ignore_errors=True)
                    if kind == "pair":
                        samples[case.name][tree.label].append(sample)
                    s.log(
                        f"  {case.name:28s} {tree.label} {kind} {i + 1}: {sample.wall_s:7.2f} s wall,"
                        f" {sample.cpu_s:7.2f} s CPU, load {load()[0]:.1f}"
                    )
                    if note is not None:
                        s.log(f"  {case.name:28s} {tree.label} check: {note}")
            if kind == "pair" and group.derived is not None:
                this_round = {name: got[tree.label][-1] for name, got in samples.items()}
                for name, figs in group.derived(this_round).items():
                    derived.setdefault(name, {t.label: [] for t in trees})[tree.label].append(figs)
    out = {case.name: _case_result(case, samples[case.name], trees, s.scratch) for case in group.cases}
    for name, figs in derived.items():
        out[name] |= _paired_figures(figs)
    return out


def _paired_figures(figs: dict[str, list[dict[str, float]]]) -> dict[str, Any]:
    """{figure: pair_stats} of each round's figures per tree ({tree: [round's {figure: value}]})."""
    a, b = figs["A"], figs.get("B", [])
    return {key: pair_stats([f[key] for f in a], [f[key] for f in b]) for key in (a[0] if a else ())}


def shown(argv: list[str], tree: Tree, scratch: Path) -> str:
    """A command as the results show it: without the program, paths relative to the tree, the
    scratch directory named SCRATCH (no path of the machine it ran on)."""
    text = " ".join(argv[1:])
    return text.replace(str(tree.root) + "/", "").replace(str(scratch), "SCRATCH")


def _case_result(
    case: Case, got: dict[str, list[Sample]], trees: list[Tree], scratch: Path
) -> dict[str, Any]:
    a = got["A"]
    b = got.get("B", [])
    res: dict[str, Any] = {
        "what": case.what,
        "command": shown(case.argv(trees[0], scratch / "CASE"), trees[0], scratch),
        "wall_s": pair_stats([x.wall_s for x in a], [x.wall_s for x in b]),
        "cpu_s": pair_stats([x.cpu_s for x in a], [x.cpu_s for x in b]),
        "max_rss_mib": pair_stats([x.max_rss_mib for x in a], [x.max_rss_mib for x in b]),
        "runs": {label: [x.as_json() for x in xs] for label, xs in got.items()},
    }
    if case.tree_rss:
        res["tree_rss_mib"] = pair_stats(
            [x.tree_rss_mib or 0.0 for x in a], [x.tree_rss_mib or 0.0 for x in b]
        )
    if case.figures is not None:
        res |= _paired_figures({label: [case.figures(x.stdout) for x in xs] for label, xs in got.items()})
    return res


def _scratch(s: Settings, name: str) -> Path:
    path = s.scratch / name.replace(" ", "_").replace("/", "_")
    shutil.rmtree(path, ignore_errors=True)
    path.mkdir(parents=True)
    return path


# --------------------------------------------------------------------------------------------
# The machine


def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def machine() -> dict[str, Any]:
    cpu = "unknown"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "kernel": platform.release(),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
    }


def free_domain() -> dict[str, str]:
    """A ROS domain no run, test or ``up`` on this machine holds now, with localhost-only discovery:
    the environment that selects it. Not held: the command given it (``gimbal-ws up``) claims it."""
    from gimbal_ws.graph.isolation import claim_domain

    claim = claim_domain()
    claim.release()
    return {"ROS_DOMAIN_ID": str(claim.domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def wait_for(cond: Callable[[], bool], timeout_s: float, what: str, period_s: float = 0.5) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise BenchError(f"{what}: not within {timeout_s:g} s")
        time.sleep(period_s)


def stop_session(proc: subprocess.Popen[bytes], grace_s: float = 30.0) -> None:
    """SIGINT to the command's session (as Ctrl-C), SIGKILL after ``grace_s``."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        _kill_group(proc.pid)
        proc.wait()
