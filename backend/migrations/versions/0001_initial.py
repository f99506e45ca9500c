"""Initial archive: runs, run_tags, run_results, run_frames.

Revision ID: 0001_initial
Revises:
Create Date: 2025-01-01
"""

import sqlalchemy as sa
from alembic import op

from backend.models import UTCDateTime

revision = "0001_initial"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "runs",
        sa.Column("id", sa.String(36), primary_key=True),
        sa.Column("name", sa.String(200), nullable=True),
        sa.Column("preset", sa.String(32), nullable=True),
        sa.Column("spec_canonical", sa.Text(), nullable=False),
        sa.Column("spec_label", sa.String(200), nullable=True),
        sa.Column("spec_hash", sa.String(64), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("version", sa.String(32), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("status_history", sa.JSON(), nullable=False),
        sa.Column("progress", sa.JSON(), nullable=True),
        sa.Column("summary", sa.JSON(), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("client", sa.String(80), nullable=True),
        sa.Column("estimated_cells", sa.Integer(), nullable=False),
        sa.Column("estimated_seconds", sa.Float(), nullable=False),
        sa.Column("job_timeout_s", sa.Integer(), nullable=False),
        sa.Column("worker_name", sa.String(200), nullable=True),
        sa.Column("wall_time_s", sa.Float(), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.Column("updated_at", UTCDateTime(), nullable=False),
        sa.Column("started_at", UTCDateTime(), nullable=True),
        sa.Column("finished_at", UTCDateTime(), nullable=True),
        sa.Column("heartbeat_at", UTCDateTime(), nullable=True),
    )
    op.create_index("ix_runs_preset", "runs", ["preset"])
    op.create_index("ix_runs_spec_hash", "runs", ["spec_hash"])
    op.create_index("ix_runs_status", "runs", ["status"])
    op.create_index("ix_runs_created_at", "runs", ["created_at"])
    op.create_index("ix_runs_cache", "runs", ["spec_hash", "version", "status"])
    op.create_index("ix_runs_client_status", "runs", ["client", "status"])

    op.create_table(
        "run_tags",
        sa.Column("run_id", sa.String(36), sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  primary_key=True),
        sa.Column("tag", sa.String(64), primary_key=True),
    )
    op.create_index("ix_run_tags_tag", "run_tags", ["tag"])

    op.create_table(
        "run_results",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("run_id", sa.String(36), sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  nullable=False, unique=True),
        sa.Column("mesh_json_gz", sa.LargeBinary(), nullable=False),
        sa.Column("mesh_npz", sa.LargeBinary(), nullable=False),
        sa.Column("curve_npz", sa.LargeBinary(), nullable=False),
        sa.Column("n_frames", sa.Integer(), nullable=False),
        sa.Column("created_at", UTCDateTime(), nullable=False),
    )

    op.create_table(
        "run_frames",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("run_id", sa.String(36), sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  nullable=False),
        sa.Column("index", sa.Integer(), nullable=False),
        sa.Column("strain", sa.Float(), nullable=False),
        sa.Column("stress_mpa", sa.Float(), nullable=False),
        sa.Column("is_peak", sa.Boolean(), nullable=False),
        sa.Column("arrays_npz", sa.LargeBinary(), nullable=False),
        sa.UniqueConstraint("run_id", "index", name="uq_run_frames_run_index"),
    )
    op.create_index("ix_run_frames_run_id", "run_frames", ["run_id"])


def downgrade() -> None:
    op.drop_table("run_frames")
    op.drop_table("run_results")
    op.drop_index("ix_run_tags_tag", table_name="run_tags")
    op.drop_table("run_tags")
    op.drop_table("runs")
