"""stage-run ownership (one attempt holds a stage), worker losses, one active job per scan

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-16
"""
from alembic import op
import sqlalchemy as sa


revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None

ACTIVE = "status IN ('queued', 'running')"


def upgrade() -> None:
    with op.batch_alter_table('stage_runs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('owner', sa.String(64), nullable=True))
        batch_op.add_column(sa.Column('worker_losses', sa.Integer(), nullable=False, server_default='0'))
    op.create_index('uq_jobs_one_active_per_scan', 'jobs', ['scan_id'], unique=True,
                    postgresql_where=sa.text(ACTIVE), sqlite_where=sa.text(ACTIVE))


def downgrade() -> None:
    op.drop_index('uq_jobs_one_active_per_scan', table_name='jobs')
    with op.batch_alter_table('stage_runs', schema=None) as batch_op:
        batch_op.drop_column('worker_losses')
        batch_op.drop_column('owner')
