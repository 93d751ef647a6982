"""What a person reads when a run stops: the failing stage's one ``ERROR …`` line and what to do
next, as the last lines on the terminal, instead of Snakemake's pseudo-tracebacks.

Snakemake logs everything through one ``logging`` logger (``snakemake.logging``), as records
that carry an ``event`` (``job_error`` with the rule and its logs, ``error`` with the exception's
class). ``RunMessages`` is a filter on that logger, installed when the workflow is parsed
(``workflow/rules/common.smk``):

- a bad config or dataset (an ``InputError`` that ``checked()`` turned into a ``WorkflowError``)
  is shown as ``ERROR <its line>`` and "nothing was run", without the pseudo-traceback;
- a failing job keeps Snakemake's "Error in rule" block and its log (``show-failed-logs``), loses
  the ``CalledProcessError`` that repeats the shell command, and the ``onerror:`` handler ends the
  run with each failed job's ``ERROR`` line, its log and what to do next;
- Ctrl-C ends with "interrupted: rerun the same command to finish" (every stage writes
  atomically and ``profiles/default`` sets ``rerun-incomplete``), not as a failure;
- a lock left by a run killed with ``kill -9`` says whether that run's process is gone (the
  ``onstart:`` handler records it) and to run ``snakemake --unlock``.

With another Snakemake whose logger differs, the filter sees nothing and Snakemake's own messages
stay as they were.
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

LOGGER = "snakemake.logging"
#: Where ``onstart`` records the running Snakemake (read when a later run finds a lock).
RUN_RECORD = Path(".snakemake") / "mgpipe-run.json"
NOTHING_RUN = (
    "Nothing was run: fix what the ERROR line names (config: config.yaml, --configfile or "
    "--config; keys: workflow/schemas/config.schema.yaml), then rerun the same command."
)
INTERRUPTED = (
    "interrupted: rerun the same command to finish (finished outputs are kept; interrupted jobs "
    "left nothing half-written and start again)"
)
_USER_STOP = ("Terminating processes on user request", "Cancelling snakemake on user request")
_NOISE = ("Exiting because a job execution failed", "At least one job did not complete")


def _text(record: logging.LogRecord) -> str:
    try:
        return record.getMessage()
    except Exception:  # a record whose args do not fit its format: leave it alone
        return str(record.msg)


def _replace(record: logging.LogRecord, text: str) -> None:
    record.msg, record.args = text, ()


def error_line(log: str | os.PathLike) -> str | None:
    """A failed job's reason: the last ``ERROR …`` line of its log (mgpipe writes one), else
    its last line (a shell rule's own message), else None."""
    try:
        lines = [ln.rstrip() for ln in Path(log).read_text(errors="replace").splitlines()]
    except OSError:
        return None
    lines = [ln for ln in lines if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("ERROR ")]
    if errors:
        return errors[-1]
    return f"ERROR {lines[-1]}" if lines else None


def _log_path(log: object) -> str:
    """Snakemake's log file (it passes a list of them), relative to here when inside."""
    if isinstance(log, (list, tuple)):
        log = log[0] if log else None
    if not log:
        return ""
    try:
        return str(Path(str(log)).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(log)


def lock_message(workdir: str | os.PathLike) -> str:
    """What to do about Snakemake's LockException in ``workdir``: is the run that holds the lock
    still going (its record from ``onstart``), or was it killed and left the lock behind?"""
    unlock = "run `snakemake --unlock` (with the same -s/-d options), then rerun the same command"
    record = read_run_record(workdir)
    where = f"ERROR {Path(workdir).resolve()}: expected a folder no other snakemake run has locked"
    if record is None:
        return (
            f"{where}, found a lock. If no snakemake is running here (a run killed with kill -9 "
            f"or by a power cut leaves its lock), {unlock}."
        )
    pid, started = record.get("pid"), record.get("started", "?")
    if isinstance(pid, int) and process_alive(pid):
        return (
            f"{where}, found the lock of snakemake pid {pid} (started {started}), still "
            "running: wait for it to finish, or stop it (Ctrl-C) and rerun."
        )
    return (
        f"{where}, found a stale lock: snakemake pid {pid} (started {started}) held it and is "
        f"gone (killed?). If none of its jobs still runs, {unlock}."
    )


def process_alive(pid: int) -> bool:
    """True when process ``pid`` exists and is a snakemake (a reused pid is not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process: cannot tell, assume it holds the lock
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return True
    return b"snakemake" in cmdline


def write_run_record(workdir: str | os.PathLike = ".") -> None:
    """``onstart``: this Snakemake holds the folder's lock now."""
    path = Path(workdir) / RUN_RECORD
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"pid": os.getpid(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    path.write_text(json.dumps(record) + "\n", encoding="utf-8")


def read_run_record(workdir: str | os.PathLike = ".") -> dict | None:
    try:
        data = json.loads((Path(workdir) / RUN_RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def clear_run_record(workdir: str | os.PathLike = ".") -> None:
    """``onsuccess``/``onerror``: the run ends and releases its lock."""
    try:
        (Path(workdir) / RUN_RECORD).unlink()
    except OSError:
        pass


class RunMessages(logging.Filter):
    """The filter on Snakemake's logger (module doc). ``raised`` holds the InputErrors the
    workflow turned into WorkflowErrors; ``failed`` the (rule, logs) of each failed job."""

    def __init__(self) -> None:
        super().__init__()
        self.raised: list[str] = []
        self.failed: list[tuple[str, list[str]]] = []
        self.interrupted = False
        self.ended = False

    @classmethod
    def install(cls) -> RunMessages:
        """One filter per process on Snakemake's logger (a re-parse reuses it)."""
        logger = logging.getLogger(LOGGER)
        for f in logger.filters:
            if isinstance(f, cls):
                return f
        messages = cls()
        logger.addFilter(messages)
        return messages

    def filter(self, record: logging.LogRecord) -> bool:
        text = _text(record)
        event = str(getattr(record, "event", "") or "")
        if self.ended:  # after the summary: only what is not the failure told again
            return record.levelno > logging.ERROR or (
                record.levelno == logging.ERROR and not any(n in text for n in _NOISE)
            )
        if any(s in text for s in _USER_STOP):
            self.interrupted = True
            return True
        if event.endswith("job_error"):
            logs = getattr(record, "log", None) or []
            self.failed.append((str(getattr(record, "rule_name", "?")), [str(x) for x in logs]))
            return not self.interrupted  # an interrupted job did not fail
        if record.levelno < logging.ERROR:
            return True
        if text.startswith("RuleException:") and "CalledProcessError" in text:
            return False  # the shell command again; "Error in rule" below says it failed
        if "Exiting because a job execution failed" in text:
            return False  # onerror's summary says it, with the reason
        if "Directory cannot be locked" in text:
            _replace(record, lock_message(os.getcwd()))
            return True
        for raised in self.raised:
            if raised in text:
                _replace(record, f"ERROR {raised}\n{NOTHING_RUN}")
                return True
        return True

    def summary(self, log: object = None) -> list[str]:
        """The run's last lines: each failed job's ERROR line, then what to do next."""
        if self.interrupted:
            return [INTERRUPTED]
        full = f" (full log: {_log_path(log)})" if _log_path(log) else ""
        if not self.failed:
            return [f"The run stopped{full}."]
        lines: list[str] = []
        by_rule: dict[str, list[str]] = {}
        for rule, logs in self.failed:
            found = [line for line in map(error_line, logs) if line]
            lines += found or [f"ERROR rule {rule} failed (it has no log)"]
            by_rule.setdefault(rule, []).extend(logs)
        n = len(self.failed)
        where = "; ".join(f"{r}: {', '.join(logs)}" if logs else r for r, logs in by_rule.items())
        several = len(lines) > 1
        lines.append(
            f"{n} job{'s' if n > 1 else ''} failed ({where}). Fix what the ERROR "
            f"line{'s' if several else ''} above name{'' if several else 's'}, then rerun the "
            f"same command: finished outputs are kept{full}."
        )
        return lines

    def end(self, log: object = None) -> None:
        """``onerror``: log the summary as the run's last lines, then hold back Snakemake's
        repetition of it ("Complete log", "Elapsed time", "At least one job did not complete")."""
        lines = self.summary(log)
        if lines:
            logging.getLogger(LOGGER).error("\n".join(lines))
        self.ended = True
