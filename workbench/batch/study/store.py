"""Where a study's rows go: in memory (:class:`MemoryStore`: the browser's studies, the bench)
or in a folder (:class:`ResultStore`: ``results.sqlite`` and ``results.csv``).

Rows (one per grid point; SQLite table ``runs`` of ``results.sqlite`` and ``results.csv``):
``point`` (the grid point's values as JSON: the row's key), a column per grid key named as
in ``[grid]``, ``status``, ``reason``, ``<state>.<metric>`` for every metric of the result
JSON and ``summary.<key>`` for every summary value; with a partner the same prefixed
``partner.`` and the benefit ratios ``benefit.<state>.<metric>`` / ``benefit.summary.<key>``
(:func:`~workbench.batch.study.benefit.benefit`). The partners' results are kept too
(table ``partner_runs``, by the partner's scenario), so a resumed sweep flies a shared
partner once.

Durability
    A row is committed to SQLite (a transaction each, synchronous = FULL) before it is
    appended to the CSV with one ``write`` and an ``fsync``; a sweep killed at any moment
    keeps every committed row, and ``--resume`` rewrites the CSV from the database (any
    torn last line goes) and runs only the grid points without a row.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sqlite3
from pathlib import Path
from typing import Any, Iterable, Mapping

from models import ConfigError

from .spec import Study


class MemoryStore:
    """Rows in memory (the GUI's studies, the bench): the interface of :class:`ResultStore`."""

    def __init__(self) -> None:
        self._rows: dict[str, dict[str, Any]] = {}
        self._partners: dict[str, dict[str, Any]] = {}

    def done_points(self) -> set[str]:
        return set(self._rows)

    def partner_results(self) -> dict[str, dict[str, Any]]:
        return dict(self._partners)

    def save_partner(self, key: str, result: Mapping[str, Any]) -> None:
        self._partners[key] = dict(result)

    def write_row(self, row: Mapping[str, Any]) -> None:
        if row["point"] in self._rows:
            raise RuntimeError(f"row {row['point']} written twice")
        self._rows[row["point"]] = dict(row)

    def rows(self) -> list[dict[str, Any]]:
        return list(self._rows.values())

    def close(self) -> None:
        pass


class ResultStore(MemoryStore):
    """``results.sqlite`` (table ``runs``; ``partner_runs``, ``meta``) and ``results.csv``
    in a folder, written row by row (module docstring: durability).

    Raises
    ------
    ConfigError
        ``--out`` when the folder holds another study's rows, or rows without
        ``resume``, or a file that is not a sweep's database.
    """

    DB = "results.sqlite"
    CSV = "results.csv"
    TABLE = "runs"

    def __init__(self, folder: str | Path, study: Study, *, resume: bool = False) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ConfigError("--out", f"{self.folder} is a file, not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.db_path = self.folder / self.DB
        self.csv_path = self.folder / self.CSV
        try:
            self.db = sqlite3.connect(self.db_path, isolation_level=None)
            self.db.execute("PRAGMA synchronous = FULL")
            self.db.execute("PRAGMA journal_mode = DELETE")
            self.db.execute(f'CREATE TABLE IF NOT EXISTS {self.TABLE} '
                            '("point" TEXT PRIMARY KEY)')
            self.db.execute("CREATE TABLE IF NOT EXISTS partner_runs "
                            "(scenario TEXT PRIMARY KEY, result TEXT NOT NULL)")
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            rows = self.db.execute(f"SELECT COUNT(*) FROM {self.TABLE}").fetchone()[0]
            found = self.db.execute("SELECT value FROM meta WHERE key = 'fingerprint'"
                                    ).fetchone()
        except sqlite3.DatabaseError as exc:
            raise ConfigError("--out", f"{self.db_path} is not a sweep's results database "
                              f"({exc})") from None
        if rows and not resume:
            self.db.close()
            raise ConfigError("--out", f"{self.folder} already holds {rows} rows of a sweep; "
                              "add --resume to run only the missing points, or choose "
                              "another folder")
        if rows and found is not None and found[0] != study.fingerprint():
            self.db.close()
            raise ConfigError("--resume", f"{self.db_path} holds rows of a different study "
                              "(its base scenario, grid keys or partner setting differ); "
                              "choose another --out folder")
        self._put_meta("fingerprint", study.fingerprint())
        self._put_meta("study", json.dumps(study.to_dict(), sort_keys=True))
        self._columns = self._table_columns()
        self._rewrite_csv()  # heals a CSV line torn by a kill; creates it for a new sweep

    def _put_meta(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def _table_columns(self) -> list[str]:
        return [r[1] for r in self.db.execute(f"PRAGMA table_info({self.TABLE})")]

    def done_points(self) -> set[str]:
        return {r[0] for r in self.db.execute(f'SELECT "point" FROM {self.TABLE}')}

    def partner_results(self) -> dict[str, dict[str, Any]]:
        return {k: json.loads(v) for k, v in self.db.execute(
            "SELECT scenario, result FROM partner_runs")}

    def save_partner(self, key: str, result: Mapping[str, Any]) -> None:
        self.db.execute("INSERT OR REPLACE INTO partner_runs (scenario, result) VALUES (?, ?)",
                        (key, json.dumps(dict(result))))

    def write_row(self, row: Mapping[str, Any]) -> None:
        """Commit one row, then append it to the CSV (rewritten when a row brings new
        columns: a model's first row, a failed run's last)."""
        new = [c for c in row if c not in self._columns]
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for c in new:
                self.db.execute(f"ALTER TABLE {self.TABLE} ADD COLUMN {_quote(c)}")
            names = list(row)
            self.db.execute(f"INSERT INTO {self.TABLE} ({', '.join(map(_quote, names))}) "
                            f"VALUES ({', '.join('?' * len(names))})",
                            [_sql_value(row[c]) for c in names])
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        if new:
            self._columns += new
            self._rewrite_csv()
        else:
            self._append_csv(row)

    def rows(self) -> list[dict[str, Any]]:
        return _stored_rows(self.db, self.TABLE)

    def _csv_line(self, values: Iterable[Any]) -> bytes:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([_csv_value(v) for v in values])
        return buf.getvalue().encode("utf-8")

    def _append_csv(self, row: Mapping[str, Any]) -> None:
        line = self._csv_line(row.get(c) for c in self._columns)
        fd = os.open(self.csv_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)  # one write: a kill leaves the line whole or absent
            os.fsync(fd)
        finally:
            os.close(fd)

    def _rewrite_csv(self) -> None:
        tmp = self.csv_path.with_name(self.csv_path.name + ".tmp")
        with open(tmp, "wb") as f:
            f.write(self._csv_line(self._columns))
            for row in self.rows():
                f.write(self._csv_line(row.get(c) for c in self._columns))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.csv_path)

    def close(self) -> None:
        self.db.close()

    @classmethod
    def read_rows(cls, folder: str | Path) -> list[dict[str, Any]]:
        """The rows stored in a sweep's folder (none when it has no database)."""
        path = Path(folder) / cls.DB
        if not path.is_file():
            return []
        db = sqlite3.connect(path)
        try:
            return _stored_rows(db, cls.TABLE)
        finally:
            db.close()


def _stored_rows(db: sqlite3.Connection, table: str) -> list[dict[str, Any]]:
    """Every row of ``table`` as {column: value}, in the order they were written."""
    cur = db.execute(f"SELECT * FROM {table} ORDER BY rowid")
    names = [d[0] for d in cur.description]
    return [dict(zip(names, r)) for r in cur]


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _sql_value(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return v


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # exact: float(text) gives the same number back
    return str(v)
