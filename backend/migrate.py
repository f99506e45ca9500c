"""Apply the archive's Alembic migrations: ``python -m backend.migrate [--url URL] [REVISION]``.

``make run`` and the docker-compose backend run this before the app starts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from alembic import command
from alembic.config import Config

from backend.core.config import get_settings

HERE = Path(__file__).resolve().parent


def alembic_config(database_url: str | None = None) -> Config:
    config = Config(str(HERE / "alembic.ini"))
    config.set_main_option("script_location", str(HERE / "migrations"))
    config.set_main_option("sqlalchemy.url", (database_url or get_settings().database_url)
                           .replace("%", "%%"))
    return config


def upgrade(database_url: str | None = None, revision: str = "head") -> None:
    command.upgrade(alembic_config(database_url), revision)


def downgrade(database_url: str | None = None, revision: str = "base") -> None:
    command.downgrade(alembic_config(database_url), revision)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("revision", nargs="?", default="head")
    parser.add_argument("--url", help="database URL (default: DATABASE_URL / Settings)")
    args = parser.parse_args(argv)
    upgrade(args.url, args.revision)


if __name__ == "__main__":
    main()
