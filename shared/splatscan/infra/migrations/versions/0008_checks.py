"""inspection checks: one checks document per registered codebook result

Revision ID: 0008_checks
Revises: 0007
Create Date: 2026-12-20
"""
from alembic import op
import sqlalchemy as sa


revision = '0008_checks'
down_revision = '0007'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        'checks',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('checks_job_id', sa.String(length=32), nullable=False),
        sa.Column('summary', sa.JSON(), nullable=False),
        sa.Column('doc', sa.JSON(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('job_id', name='uq_checks_job'),
    )
    op.create_index('ix_checks_scan_id', 'checks', ['scan_id'], unique=False)


def downgrade() -> None:
    op.drop_index('ix_checks_scan_id', table_name='checks')
    op.drop_table('checks')
