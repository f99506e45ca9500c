"""Parameter studies: the studies table.

Revision ID: 0002_studies
Revises: 0001_initial
Create Date: 2026-12-12
"""

import sqlalchemy as sa
from alembic import op

from backend.models import UTCDateTime

revision = "0002_studies"
down_revision = "0001_initial"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "studies",
        sa.Column("id", sa.String(36), primary_key=True),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("name", sa.String(200), nullable=True),
        sa.Column("base_spec_hash", sa.String(64), nullable=False),
        sa.Column("points", sa.JSON(), nullable=False),
        sa.Column("client", sa.String(80), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("studies")
