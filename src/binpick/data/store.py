"""The attempt store: every grasp attempt, in one crash-safe SQLite file (WAL mode).

Each attempt is one row, committed in its own transaction with ``synchronous=FULL``: killing the
writer at any moment loses at most the attempt in flight, and readers (a trainer, ``binpick
validate``) see every committed attempt while the collector keeps writing.  A row holds the scene
(id, seed, episode, step), the planar action (x, y, a, primitive) and the adapted one (z, b, c),
the selection method and its parameters, the estimated and the real reward, the final gripper
width, the controller's outputs, timings, what the gripper touched, and the training image: the
orthographic RGBD crop around the grasp in the grasp frame (``crop_size`` px, larger than the
network's window so that augmentations can shift it), compressed.

Errors are clear and leave the file as it was: a file that is not a binpick store, a store of
another schema version, a store locked by another writer, or a full disk.
"""

from __future__ import annotations

import functools
import io
import json
import os
import sqlite3
import time
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..cell.protocol import COLLISION_KINDS
from ..errors import StoreError
from .validity import FINITE_COLUMNS, MAX_PRIMITIVES, attempt_problem

__all__ = ["Attempt", "AttemptStore", "StoreError", "SCHEMA_VERSION", "attempt_problem"]

SCHEMA_VERSION = 1
_APPLICATION_ID = 0x42504B31  # "BPK1": marks the file as a binpick attempt store

_COLUMNS = (
    ("scene_id", "TEXT"),
    ("scene_seed", "INTEGER"),
    ("episode", "INTEGER"),
    ("step", "INTEGER"),
    ("x", "REAL"),
    ("y", "REAL"),
    ("a", "REAL"),
    ("primitive", "INTEGER"),
    ("z", "REAL"),
    ("b", "REAL"),
    ("c", "REAL"),
    ("method", "TEXT"),
    ("method_params", "TEXT"),
    ("estimated_reward", "REAL"),
    ("reward", "INTEGER"),
    ("final_width", "REAL"),
    ("controller", "TEXT"),
    ("timings", "TEXT"),
    ("collisions", "TEXT"),
    ("mode", "TEXT"),
    ("object_count", "INTEGER"),
    ("model_version", "INTEGER"),
    ("crop", "BLOB"),
    ("created", "REAL"),
)


_JSON_COLUMNS = ("method_params", "controller", "timings", "collisions")
"""Columns that hold JSON text."""


def _read_errors(method):
    """A damaged file met while reading becomes a StoreError naming it (not sqlite3's traceback)."""

    @functools.wraps(method)
    def reading(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except sqlite3.DatabaseError as error:
            raise StoreError(
                f"{self.path}: {self._explain(error)}; restore it from a copy or start a new run"
            ) from None

    return reading


@dataclass
class Attempt:
    """One grasp attempt as stored (the crop as arrays; see :meth:`AttemptStore.add`)."""

    scene_id: str
    scene_seed: int
    episode: int
    step: int
    x: float
    y: float
    a: float
    primitive: int
    z: float
    b: float
    c: float
    method: str
    reward: int
    final_width: float
    estimated_reward: float = float("nan")
    method_params: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    collisions: list = field(default_factory=list)
    mode: str = "6dof"
    object_count: int = 0
    model_version: int = 0
    crop_height: np.ndarray | None = None
    """(S, S) float32 heights [m] around the grasp, in the grasp frame; NaN unknown."""
    crop_color: np.ndarray | None = None
    """(S, S, 3) uint8 RGB, or None."""
    id: int | None = None
    created: float = 0.0


def _encode_crop(height: np.ndarray | None, color: np.ndarray | None) -> bytes | None:
    if height is None:
        return None
    buffer = io.BytesIO()
    arrays = {"height": np.asarray(height, dtype=np.float16)}
    if color is not None:
        arrays["color"] = np.asarray(color, dtype=np.uint8)
    np.savez(buffer, **arrays)
    return zlib.compress(buffer.getvalue(), 6)


def _decode_crop(blob: bytes | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    if blob is None:
        return None, None
    with np.load(io.BytesIO(zlib.decompress(blob)), allow_pickle=False) as archive:
        height = archive["height"].astype(np.float32)
        color = archive["color"] if "color" in archive.files else None
    return height, color


def _schema_statements() -> list[str]:
    columns = ", ".join(f"{name} {kind}" for name, kind in _COLUMNS)
    return [
        f"CREATE TABLE attempts (id INTEGER PRIMARY KEY AUTOINCREMENT, {columns})",
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)",
        "CREATE INDEX attempts_scene ON attempts (scene_id)",
        f"PRAGMA application_id = {_APPLICATION_ID}",
        f"PRAGMA user_version = {SCHEMA_VERSION}",
    ]


def _create_empty_store(path: Path, timeout: float) -> None:
    """Write an empty store with its schema beside ``path``, then rename it into place (atomic)."""
    partial = path.with_name(path.name + ".creating")
    partial.unlink(missing_ok=True)
    try:
        connection = sqlite3.connect(str(partial), timeout=timeout, isolation_level=None)
        try:
            for statement in _schema_statements():
                connection.execute(statement)
        finally:
            connection.close()
    except sqlite3.DatabaseError as error:
        partial.unlink(missing_ok=True)
        raise StoreError(f"{path}: cannot create the attempt store ({error})") from None
    os.replace(partial, path)


class AttemptStore:
    """Open (or create, with ``create=True``) an attempt store at ``path``.

    Use one writer process; any number of readers may open the same file with ``readonly=True``.
    """

    def __init__(self, path: str | os.PathLike, create: bool = False, readonly: bool = False, timeout: float = 5.0):
        self.path = Path(path)
        exists = self.path.exists()
        if not exists and not create:
            raise StoreError(f"{self.path}: no such attempt store")
        if not exists and not readonly:
            # Readers polling a run that is just starting must never see a file without its schema.
            _create_empty_store(self.path, timeout)
            exists = True
        if exists and self.path.stat().st_size > 0:
            with open(self.path, "rb") as handle:
                if handle.read(16) != b"SQLite format 3\x00":
                    raise StoreError(f"{self.path}: not a binpick attempt store (not an SQLite file)")
        uri = f"file:{self.path}?mode=ro" if readonly else str(self.path)
        try:
            self.connection = sqlite3.connect(uri, uri=readonly, timeout=timeout, isolation_level=None)
            self.connection.execute("PRAGMA busy_timeout = %d" % int(timeout * 1000))
            if not readonly:
                self.connection.execute("PRAGMA journal_mode = WAL")
                self.connection.execute("PRAGMA synchronous = FULL")
            self._check_or_create(create and not readonly)
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path}: {self._explain(error)}") from None

    @staticmethod
    def _explain(error: sqlite3.Error) -> str:
        text = str(error)
        if "locked" in text or "busy" in text:
            return f"the store is locked by another writer ({text}); only one collector may write"
        if "full" in text:
            return f"the disk is full ({text}); nothing was written"
        if "not a database" in text or "malformed" in text:
            return f"not a binpick attempt store, or damaged ({text})"
        return text

    def _check_or_create(self, create: bool) -> None:
        application = self.connection.execute("PRAGMA application_id").fetchone()[0]
        version = self.connection.execute("PRAGMA user_version").fetchone()[0]
        tables = {row[0] for row in self.connection.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if application == 0 and not tables:
            if not create:
                raise StoreError(f"{self.path}: empty file, not an attempt store")
            with self._transaction():
                for statement in _schema_statements():
                    self.connection.execute(statement)
            return
        if application != _APPLICATION_ID:
            raise StoreError(f"{self.path}: not a binpick attempt store (an SQLite file of something else)")
        if version != SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: attempt store schema version {version}, this binpick reads version "
                f"{SCHEMA_VERSION}; convert it or use the matching binpick version"
            )

    def _transaction(self):
        connection = self.connection

        class _Transaction:
            def __enter__(self_inner):
                connection.execute("BEGIN IMMEDIATE")

            def __exit__(self_inner, kind, value, traceback):
                if kind is None:
                    connection.execute("COMMIT")
                elif connection.in_transaction:  # SQLite may already have rolled back (disk full)
                    connection.execute("ROLLBACK")
                return False

        return _Transaction()

    def close(self) -> None:
        self.connection.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing

    def add(self, attempt: Attempt) -> int:
        """Append one attempt in its own committed transaction; returns its id.  An attempt that
        :meth:`validate` would reject (a reward other than 0 or 1, a missing or non-finite action or
        width, an unknown collision kind) is refused with a StoreError and nothing is stored."""
        problem = attempt_problem(attempt)
        if problem:
            raise StoreError(f"{self.path}: refused to store attempt {attempt.scene_id}/{attempt.step}: {problem}")
        record = asdict(attempt)
        record["method_params"] = json.dumps(attempt.method_params)
        record["controller"] = json.dumps(attempt.controller)
        record["timings"] = json.dumps(attempt.timings)
        record["collisions"] = json.dumps(list(attempt.collisions))
        record["crop"] = _encode_crop(attempt.crop_height, attempt.crop_color)
        record["created"] = attempt.created or time.time()
        names = [name for name, _ in _COLUMNS]
        values = [record[name] for name in names]
        try:
            with self._transaction():
                cursor = self.connection.execute(
                    f"INSERT INTO attempts ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})", values
                )
            return int(cursor.lastrowid)
        except sqlite3.Error as error:
            raise StoreError(f"{self.path}: {self._explain(error)}") from None

    def set_meta(self, key: str, value) -> None:
        with self._transaction():
            self.connection.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, json.dumps(value)))

    @_read_errors
    def get_meta(self, key: str, default=None):
        row = self.connection.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        try:
            return json.loads(row[0]) if row else default
        except (TypeError, ValueError):
            raise StoreError(
                f"{self.path}: the run's {key!r} is not JSON (the store was edited); start a new run"
            ) from None

    # ------------------------------------------------------------------ reading

    @_read_errors
    def __len__(self) -> int:
        return int(self.connection.execute("SELECT COUNT(*) FROM attempts").fetchone()[0])

    @_read_errors
    def attempts(self, start: int = 0, with_crops: bool = True, end: int | None = None) -> list[Attempt]:
        """Attempts with ``start < id <= end`` (``end`` None: all after ``start``), oldest first."""
        names = [name for name, _ in _COLUMNS]
        end = -1 if end is None else end
        rows = self.connection.execute(
            f"SELECT id, {', '.join(names)} FROM attempts WHERE id > ? AND (? < 0 OR id <= ?) ORDER BY id",
            (start, end, end),
        )
        result = []
        for row in rows:
            record = dict(zip(["id", *names], row))
            blob = record.pop("crop")
            height, color = _decode_crop(blob) if with_crops else (None, None)
            for key in ("method_params", "controller", "timings", "collisions"):
                record[key] = json.loads(record[key]) if record[key] else ({} if key != "collisions" else [])
            result.append(Attempt(**record, crop_height=height, crop_color=color))
        return result

    @_read_errors
    def summary(self) -> dict:
        """Counts and rates by exploration method (for progress lines and ``validate``)."""
        total, successes = self.connection.execute("SELECT COUNT(*), COALESCE(SUM(reward), 0) FROM attempts").fetchone()
        methods = dict(self.connection.execute("SELECT method, COUNT(*) FROM attempts GROUP BY method").fetchall())
        scenes = self.connection.execute("SELECT COUNT(DISTINCT scene_id) FROM attempts").fetchone()[0]
        return {
            "attempts": int(total),
            "successes": int(successes),
            "scenes": int(scenes),
            "methods": methods,
            "schema_version": SCHEMA_VERSION,
        }

    @_read_errors
    def validate(self) -> dict:
        """Integrity check, schema, and every row sound: ids without gaps, no attempt stored twice
        (the same scene, episode and step), a reward of 0 or 1, a finite action and width, a primitive
        of the run's, a scene, method and mode, collisions of known kinds, its JSON fields parseable,
        its crop decodable; raises StoreError naming the rows on a problem."""
        check = self.connection.execute("PRAGMA integrity_check").fetchone()[0]
        if check != "ok":
            raise StoreError(f"{self.path}: integrity check failed: {check}")
        for problem, rows in self._row_problems():
            if rows:
                raise StoreError(f"{self.path}: {len(rows)} attempt(s) {problem}, e.g. ids {rows[:5]}")
        return {**self.summary(), "integrity": "ok"}

    def _row_problems(self):
        """(what is wrong, ids of the rows it is wrong with) for each check of :meth:`validate`."""
        ids = [row[0] for row in self.connection.execute("SELECT id FROM attempts ORDER BY id")]
        gaps = [b for a, b in zip(ids, ids[1:]) if b != a + 1] + ([ids[0]] if ids and ids[0] != 1 else [])
        yield "after a gap in the ids (rows were deleted)", gaps
        twice = (
            "SELECT id FROM attempts WHERE id NOT IN (SELECT MIN(id) FROM attempts GROUP BY scene_id, episode, step)"
        )
        yield "stored twice (the same scene, episode and step)", [row[0] for row in self.connection.execute(twice)]
        rewards = "SELECT id FROM attempts WHERE reward IS NULL OR reward NOT IN (0, 1)"
        yield "without a reward of 0 or 1", [row[0] for row in self.connection.execute(rewards)]
        unsound = " OR ".join(f"{name} IS NULL OR typeof({name}) NOT IN ('real', 'integer') OR abs({name}) > 1e300"
                              for name in FINITE_COLUMNS)  # fmt: skip
        yield "with a missing or non-finite action or width", self._ids(unsound)
        primitives = "primitive IS NULL OR typeof(primitive) != 'integer' OR primitive < 0 OR primitive >= ?"
        yield "with a primitive outside the run's", self._ids(primitives, (self._primitive_count(),))
        texts = "scene_id IS NULL OR method IS NULL OR mode IS NULL OR mode NOT IN ('6dof', 'planar')"
        yield "without a scene, a method or a mode (6dof or planar)", self._ids(texts)
        yield "with collisions that are not a list of known kinds", self._bad_collision_rows()
        yield "with a JSON field that does not parse", self._bad_json_rows()
        yield "with undecodable images", self._bad_crop_rows()

    def _ids(self, where: str, parameters: tuple = ()) -> list[int]:
        return [row[0] for row in self.connection.execute(f"SELECT id FROM attempts WHERE {where}", parameters)]

    def _primitive_count(self) -> int:
        """Primitives of the run that wrote the store (its config's network), else a generous bound."""
        config = self.get_meta("config") or {}
        network = config.get("network") if isinstance(config, dict) else None
        count = network.get("primitives") if isinstance(network, dict) else None
        return count if isinstance(count, int) and count > 0 else MAX_PRIMITIVES

    def _bad_collision_rows(self) -> list[int]:
        bad = []
        for attempt_id, text in self.connection.execute("SELECT id, collisions FROM attempts"):
            try:
                kinds = json.loads(text) if text else []
            except (TypeError, ValueError):
                continue  # counted as JSON that does not parse
            if not isinstance(kinds, list) or any(kind not in COLLISION_KINDS for kind in kinds):
                bad.append(attempt_id)
        return bad

    def _bad_json_rows(self) -> list[int]:
        bad = []
        for attempt_id, *texts in self.connection.execute(f"SELECT id, {', '.join(_JSON_COLUMNS)} FROM attempts"):
            try:
                [json.loads(text) for text in texts if text]
            except (TypeError, ValueError):
                bad.append(attempt_id)
        return bad

    def _bad_crop_rows(self) -> list[int]:
        bad = []
        for attempt_id, blob in self.connection.execute("SELECT id, crop FROM attempts"):
            try:
                _decode_crop(blob)
            except Exception:  # any decoding failure is a damaged row
                bad.append(attempt_id)
        return bad

    @_read_errors
    def export(self, path: str | os.PathLike) -> Path:
        """Write all attempts as NumPy arrays into one ``.npz`` (crops stacked; NaN where missing)."""
        attempts = self.attempts()
        path = Path(path)
        arrays = {
            name: np.array([getattr(a, name) for a in attempts])
            for name in (
                "id",
                "scene_seed",
                "episode",
                "step",
                "x",
                "y",
                "a",
                "primitive",
                "z",
                "b",
                "c",
                "reward",
                "final_width",
                "estimated_reward",
                "object_count",
            )
        }
        arrays["scene_id"] = np.array([a.scene_id for a in attempts])
        arrays["method"] = np.array([a.method for a in attempts])
        with_crops = [a for a in attempts if a.crop_height is not None]
        if with_crops:
            arrays["crop_height"] = np.stack([a.crop_height for a in with_crops])
            if all(a.crop_color is not None for a in with_crops):
                arrays["crop_color"] = np.stack([a.crop_color for a in with_crops])
            arrays["crop_id"] = np.array([a.id for a in with_crops])
        np.savez_compressed(path, **arrays)
        return path
