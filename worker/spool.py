"""A finished result the archive could not take is kept on the worker's disk, never lost.

``persist`` stores a result with bounded retries (Settings.persist_attempts, the delay
doubling from persist_retry_delay_s); if the archive still does not answer, the result is
written to ``Settings.spool_dir/<run id>.zip`` (a temporary file renamed into place, so a
spool file is whole or absent). ``record_spooled`` stores the spooled results once the
archive answers again; the worker runs it at start and every spool_retry_interval_s
(``start_recorder``), and deletes a file only once its result is stored (or the run no
longer wants it: canceled, or finished by another copy of the job).

A spool file is a zip: ``result.json`` (summary, timings, progress, frame list) and one
member per binary blob. No pickle: the files are data, whoever wrote them.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlalchemy.exc import IntegrityError, SQLAlchemyError

from backend import crud
from backend.core.config import Settings

log = logging.getLogger(__name__)

#: Held while recording spooled results, and by the worker while it forks a work-horse:
#: a fork in the middle of a write would hand the horse a held archive lock.
FORK_GUARD = threading.Lock()


def _save(session, run_id: str, result: dict[str, Any]) -> bool:
    """crud.save_result; False if the run no longer takes it, or if another copy of this
    job stored it concurrently (unique run id / frame)."""
    try:
        return crud.save_result(session, run_id=run_id, **result)
    except IntegrityError:
        session.rollback()
        return False


def persist(sessions, *, run_id: str, result: dict[str, Any], settings: Settings,
            sleep: Callable[[float], None] = time.sleep) -> str:
    """Store `result` (the keyword arguments of crud.save_result, less the session).
    Returns 'stored', 'not stored' (the run no longer running) or 'spooled'."""
    delay = settings.persist_retry_delay_s
    for attempt in range(1, settings.persist_attempts + 1):
        try:
            with sessions() as session:
                saved = _save(session, run_id, result)
            return "stored" if saved else "not stored"
        except SQLAlchemyError as exc:
            if attempt == settings.persist_attempts:
                path = spool(settings.spool_dir, run_id=run_id, result=result)
                log.error("run %s: the archive did not take the result after %d tries (%s); "
                          "kept in %s until it does", run_id, attempt, exc, path)
                return "spooled"
            log.warning("run %s: storing the result failed (try %d of %d: %s); again in %g s",
                        run_id, attempt, settings.persist_attempts, exc, delay)
            sleep(delay)
            delay *= 2
    raise AssertionError("unreachable")


def spool(directory: Path, *, run_id: str, result: dict[str, Any]) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / f"{run_id}.zip"
    partial = directory / f".{run_id}.zip.partial"
    frames = result["frames"]
    manifest = {
        "run_id": run_id, "summary": result["summary"], "wall_time_s": result["wall_time_s"],
        "progress": result.get("progress"),
        "frames": [{"index": f.index, "strain": f.strain, "stress_mpa": f.stress_mpa,
                    "is_peak": f.is_peak} for f in frames]}
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_STORED) as archive:
        archive.writestr("result.json", json.dumps(manifest, allow_nan=False))
        for name in ("mesh_json_gz", "mesh_npz", "curve_npz"):
            archive.writestr(name, result[name])
        for position, frame in enumerate(frames):
            archive.writestr(f"frame-{position}", frame.arrays_npz)
    with open(partial, "rb") as handle:
        os.fsync(handle.fileno())
    os.replace(partial, final)
    return final


def load(path: Path) -> tuple[str, dict[str, Any]]:
    with zipfile.ZipFile(path) as archive:
        manifest = json.loads(archive.read("result.json"))
        frames = [crud.FrameBlob(arrays_npz=archive.read(f"frame-{position}"), **frame)
                  for position, frame in enumerate(manifest["frames"])]
        result = {name: archive.read(name) for name in ("mesh_json_gz", "mesh_npz", "curve_npz")}
    result.update(frames=frames, summary=manifest["summary"],
                  wall_time_s=manifest["wall_time_s"], progress=manifest["progress"])
    return manifest["run_id"], result


def record_spooled(sessions, directory: Path) -> int:
    """Store what the spool holds; returns how many files were settled (and removed)."""
    settled = 0
    for path in sorted(directory.glob("*.zip")) if directory.is_dir() else ():
        run_id, result = load(path)
        with FORK_GUARD:
            try:
                with sessions() as session:
                    saved = _save(session, run_id, result)
                    if not saved:
                        run = crud.get_run(session, run_id=run_id)
                        log.info("run %s: spooled result not needed (the run is %s)", run_id,
                                 run.status if run else "deleted")
            except SQLAlchemyError as exc:
                log.info("run %s: the archive still does not answer (%s)", run_id, exc)
                return settled
        path.unlink()
        settled += 1
        if saved:
            log.warning("run %s: spooled result stored in the archive", run_id)
    return settled


def start_recorder(sessions, settings: Settings) -> threading.Thread:
    """A daemon thread of the worker's main process that records spooled results."""

    def loop() -> None:
        while True:
            try:
                record_spooled(sessions, settings.spool_dir)
            except Exception:  # never let the recorder die: the results wait on disk
                log.exception("recording spooled results failed")
            time.sleep(settings.spool_retry_interval_s)

    thread = threading.Thread(target=loop, name="spool-recorder", daemon=True)
    thread.start()
    return thread
