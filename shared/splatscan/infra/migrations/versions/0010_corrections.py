"""inspectors' corrections: the scan's edit log, the edits an inventory job could not take, and the
corrected state on each asset (edited, deleted, attributes, merged into, origin)

Revision ID: 0010_corrections
Revises: 0009_comparisons
Create Date: 2026-12-25
"""
import sqlalchemy as sa
from alembic import op

revision = '0010_corrections'
down_revision = '0009_comparisons'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        'asset_edits',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('edit_id', sa.String(length=32), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('object_id', sa.Integer(), nullable=True),
        sa.Column('asset_ids', sa.JSON(), nullable=False),
        sa.Column('kind', sa.String(length=16), nullable=False),
        sa.Column('edit', sa.JSON(), nullable=False),
        sa.Column('comment', sa.Text(), nullable=True),
        sa.Column('key_id', sa.String(length=32), nullable=False),
        sa.Column('key_name', sa.String(length=128), nullable=False),
        sa.Column('org_name', sa.String(length=128), nullable=False),
        sa.Column('reverts', sa.String(length=32), nullable=True),
        sa.Column('reverted_by', sa.String(length=32), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('edit_id'),
    )
    op.create_index('ix_asset_edits_scan', 'asset_edits', ['scan_id', 'id'], unique=False)
    op.create_index('ix_asset_edits_scan_object', 'asset_edits', ['scan_id', 'object_id', 'id'], unique=False)
    op.create_table(
        'edit_conflicts',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('edit_id', sa.String(length=32), nullable=False),
        sa.Column('reason', sa.String(length=32), nullable=False),
        sa.Column('detail', sa.Text(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['edit_id'], ['asset_edits.edit_id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('job_id', 'edit_id', name='uq_edit_conflicts_job_edit'),
    )
    op.create_index('ix_edit_conflicts_scan_job', 'edit_conflicts', ['scan_id', 'job_id'], unique=False)
    with op.batch_alter_table('assets', schema=None) as batch_op:
        batch_op.add_column(sa.Column('edited', sa.Boolean(), nullable=False, server_default=sa.text('false')))
        batch_op.add_column(sa.Column('deleted', sa.Boolean(), nullable=False, server_default=sa.text('false')))
        batch_op.add_column(sa.Column('attributes', sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column('merged_into', sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column('origin', sa.String(length=16), nullable=True))
    with op.batch_alter_table('scans', schema=None) as batch_op:
        batch_op.add_column(sa.Column('corrected_assets', sa.Integer(), nullable=False, server_default=sa.text('0')))
        batch_op.add_column(sa.Column('edit_conflicts', sa.Integer(), nullable=False, server_default=sa.text('0')))


def downgrade() -> None:
    with op.batch_alter_table('scans', schema=None) as batch_op:
        batch_op.drop_column('edit_conflicts')
        batch_op.drop_column('corrected_assets')
    with op.batch_alter_table('assets', schema=None) as batch_op:
        for name in ('origin', 'merged_into', 'attributes', 'deleted', 'edited'):
            batch_op.drop_column(name)
    op.drop_index('ix_edit_conflicts_scan_job', table_name='edit_conflicts')
    op.drop_table('edit_conflicts')
    op.drop_index('ix_asset_edits_scan_object', table_name='asset_edits')
    op.drop_index('ix_asset_edits_scan', table_name='asset_edits')
    op.drop_table('asset_edits')
