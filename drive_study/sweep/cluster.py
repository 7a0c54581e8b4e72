"""Running a sweep on Dask (a LocalCluster of single-threaded worker processes, or an existing
scheduler) with a progress bar on stderr."""
import math
import pathlib
import sys
import tempfile
import time
import uuid
import zipfile

from .grid import PARAMS, RESULTS
from .runner import cell_task, reference_task
from .store import DASK_ERROR

PACKAGE = pathlib.Path(__file__).resolve().parent.parent


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def package_zip():
    """This package as a zip (for `client.upload_file`: a worker puts it on its import path)."""
    path = pathlib.Path(tempfile.mkdtemp(prefix="drive_study-")) / "drive_study.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(PACKAGE.rglob("*.py")):
            z.write(f, f.relative_to(PACKAGE.parent))
    return str(path)


def _hms(s):
    if not math.isfinite(s):
        return "--:--"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Progress:
    def __init__(self, total, stream=sys.stderr, every_s=5.0):
        self.total, self.done, self.errors = total, 0, 0
        self.stream, self.every = stream, every_s
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.t0 = self.last = time.perf_counter()

    def update(self, error=False):
        self.done += 1
        self.errors += bool(error)
        now = time.perf_counter()
        if self.tty or self.done == self.total or now - self.last >= self.every:
            self.last = now
            self.render(now)

    def render(self, now=None):
        el = (now or time.perf_counter()) - self.t0
        rate = self.done / el if el > 0 else float("nan")
        eta = (self.total - self.done) / rate if self.done else float("nan")
        width = 28
        fill = int(width * self.done / self.total) if self.total else width
        line = (f"sweep [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} cells  "
                f"{rate:.2f} cells/s  elapsed {_hms(el)}  ETA {_hms(eta)}"
                + (f"  ({self.errors} with error)" if self.errors else ""))
        if self.tty:
            end = "\n" if self.done == self.total else ""
            self.stream.write("\r" + line + "\x1b[K" + end)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _ignore_sigint():
    """Run on each LocalCluster worker (its main thread): the terminal's Ctrl-C reaches the
    whole process group; the client handles it and closes the workers itself."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_dask(args, pending, settings, appender):
    """Submits the pending cells (and their reference motors) and collects the rows as they
    finish. Returns (rows, info)."""
    from dask.distributed import Client, LocalCluster, as_completed

    t_start = time.perf_counter()
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
        # ship the code (and, on request, the FMUs) to the workers, also to those joining later
        client.upload_file(package_zip())
        if args.upload_fmus:
            client.upload_file(str(args.modulator), load=False)
            client.upload_file(str(args.motor), load=False)
        where = f"scheduler {args.scheduler}"
    else:
        # loopback only: nothing of a local sweep listens on the machine's other interfaces
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
        client.run(_ignore_sigint)  # Ctrl-C stops the client, which then closes its workers
        where = f"LocalCluster of {args.workers} worker process{'es' if args.workers > 1 else ''}"
    rows = []
    try:
        info = client.scheduler_info()
        workers = info.get("workers", {})
        threads = sum(w.get("nthreads", 1) for w in workers.values())
        log(f"dask: {where}, {len(workers)} workers, {threads} threads "
            f"(up in {time.perf_counter() - t_start:.1f} s)")
        token = uuid.uuid4().hex[:8]
        refs, users = {}, {}
        for cell in pending:
            k = (float(cell["slip"]), float(cell["fs"]))
            if k not in refs:
                refs[k] = client.submit(reference_task, settings, k[0], k[1], pure=False,
                                        key=f"reference-{k[0]!r}-{k[1]!r}-{token}")
                users[k] = 0
            users[k] += 1
        futures, what = [], {}
        for n, cell in enumerate(pending):
            k = (float(cell["slip"]), float(cell["fs"]))
            f = client.submit(cell_task, cell, settings, refs[k], pure=False, key=f"cell-{n}-{token}")
            futures.append(f)
            what[f.key] = (cell, k)
        progress = Progress(len(pending))
        t_cells = time.perf_counter()
        for f in as_completed(futures):
            cell, k = what[f.key]
            if f.status == "finished":
                row = f.result()
            else:
                exc = f.exception()
                row = {c: cell.get(c) for c in PARAMS}
                row.update({c: None for c in RESULTS})
                row["error"] = f"{DASK_ERROR}{type(exc).__name__}: {exc}".replace("\n", " ")
            f.release()
            users[k] -= 1
            if users[k] == 0:
                refs.pop(k).release()
            rows.append(row)
            appender.add(row)
            progress.update(error=bool(row.get("error")))
        compute_s = time.perf_counter() - t_cells
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows, {"where": where, "workers": len(workers), "threads": threads,
                  "cells": len(pending), "compute_s": compute_s,
                  "wall_s": time.perf_counter() - t_start,
                  "cells_per_s": len(pending) / compute_s if compute_s > 0 else None}
