"""inventory history (assets per job, not per scan) and idempotency keys

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-16
"""
from alembic import op
import sqlalchemy as sa


revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('assets', schema=None) as batch_op:
        batch_op.drop_constraint('uq_assets_scan_object', type_='unique')
        batch_op.drop_index('ix_assets_scan_label_conf')
        batch_op.drop_index('ix_assets_scan_conf')
        batch_op.drop_index('ix_assets_scan_centre')
        batch_op.create_unique_constraint('uq_assets_job_object', ['job_id', 'object_id'])
        batch_op.create_index('ix_assets_job_conf', ['job_id', 'confidence', 'object_id'], unique=False)
        batch_op.create_index('ix_assets_job_label_conf', ['job_id', 'label', 'confidence', 'object_id'], unique=False)
        batch_op.create_index('ix_assets_job_centre', ['job_id', 'cx', 'cy', 'cz'], unique=False)
        batch_op.create_index('ix_assets_scan_id', ['scan_id'], unique=False)
    op.create_table(
        'idempotency_keys',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('org_id', sa.Integer(), nullable=False),
        sa.Column('key', sa.String(length=255), nullable=False),
        sa.Column('route', sa.String(length=512), nullable=False),
        sa.Column('request_sha256', sa.String(length=64), nullable=False),
        sa.Column('status_code', sa.Integer(), nullable=True),
        sa.Column('response_body', sa.Text(), nullable=True),
        sa.Column('response_headers', sa.JSON(), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['org_id'], ['organisations.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('org_id', 'route', 'key', name='uq_idempotency_org_route_key'),
    )


def downgrade() -> None:
    op.drop_table('idempotency_keys')
    with op.batch_alter_table('assets', schema=None) as batch_op:
        batch_op.drop_index('ix_assets_scan_id')
        batch_op.drop_index('ix_assets_job_centre')
        batch_op.drop_index('ix_assets_job_label_conf')
        batch_op.drop_index('ix_assets_job_conf')
        batch_op.drop_constraint('uq_assets_job_object', type_='unique')
        batch_op.create_index('ix_assets_scan_centre', ['scan_id', 'cx', 'cy', 'cz'], unique=False)
        batch_op.create_index('ix_assets_scan_conf', ['scan_id', 'confidence', 'object_id'], unique=False)
        batch_op.create_index('ix_assets_scan_label_conf', ['scan_id', 'label', 'confidence', 'object_id'], unique=False)
        batch_op.create_unique_constraint('uq_assets_scan_object', ['scan_id', 'object_id'])
