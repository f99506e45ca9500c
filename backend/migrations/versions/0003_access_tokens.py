"""Access tokens per person (hashes only) and the archive's event log (deletions, token
changes).

Revision ID: 0003_access_tokens
Revises: 0002_studies
Create Date: 2026-12-15
"""

import sqlalchemy as sa
from alembic import op

from backend.models import UTCDateTime

revision = "0003_access_tokens"
down_revision = "0002_studies"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "access_tokens",
        sa.Column("id", sa.String(16), primary_key=True),
        sa.Column("name", sa.String(120), nullable=False),
        sa.Column("scope", sa.String(16), nullable=False),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.Column("revoked_at", UTCDateTime(), nullable=True),
    )
    op.create_table(
        "archive_events",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("action", sa.String(32), nullable=False),
        sa.Column("target", sa.String(64), nullable=False),
        sa.Column("actor", sa.String(160), nullable=False),
        sa.Column("detail", sa.JSON(), nullable=True),
        sa.Column("at", UTCDateTime(), nullable=False),
    )
    op.create_index("ix_archive_events_at", "archive_events", ["at"])


def downgrade() -> None:
    op.drop_index("ix_archive_events_at", "archive_events")
    op.drop_table("archive_events")
    op.drop_table("access_tokens")
