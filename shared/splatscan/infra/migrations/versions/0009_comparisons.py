"""re-scan comparisons: one row per comparison of a scan with a baseline scan; assets gain
their change class and the baseline's asset id

Revision ID: 0009_comparisons
Revises: 0008_checks
Create Date: 2026-12-20
"""
from alembic import op
import sqlalchemy as sa


revision = '0009_comparisons'
down_revision = '0008_checks'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        'comparisons',
        sa.Column('id', sa.String(length=32), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('baseline_scan_id', sa.String(length=32), nullable=False),
        sa.Column('baseline_job_id', sa.String(length=32), nullable=False),
        sa.Column('result_job_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('summary', sa.JSON(), nullable=True),
        sa.Column('doc', sa.JSON(), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['baseline_scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_index('ix_comparisons_scan_id', 'comparisons', ['scan_id'], unique=False)
    op.add_column('assets', sa.Column('change', sa.String(length=16), nullable=True))
    op.add_column('assets', sa.Column('baseline_asset_id', sa.Integer(), nullable=True))


def downgrade() -> None:
    op.drop_column('assets', 'baseline_asset_id')
    op.drop_column('assets', 'change')
    op.drop_index('ix_comparisons_scan_id', table_name='comparisons')
    op.drop_table('comparisons')
