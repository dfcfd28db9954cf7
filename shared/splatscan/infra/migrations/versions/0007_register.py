"""the asset register: registers, storeys, rooms; assets' placements and evidence

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-20
"""
from alembic import op
import sqlalchemy as sa


revision = '0007'
down_revision = '0006'
branch_labels = None
depends_on = None

_ASSET_COLUMNS = (
    ('storey', sa.String(length=32)), ('room', sa.String(length=64)),
    ('bx', sa.Float()), ('by', sa.Float()), ('bz', sa.Float()),
    ('obox', sa.JSON()), ('room_position', sa.JSON()), ('global_id', sa.String(length=22)),
    ('evidence', sa.JSON()), ('evidence_key', sa.String(length=1024)),
)


def upgrade() -> None:
    op.create_table(
        'registers',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('register_job_id', sa.String(length=32), nullable=False),
        sa.Column('token', sa.String(length=32), nullable=False),
        sa.Column('frame', sa.JSON(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('job_id', name='uq_registers_job'),
    )
    op.create_index('ix_registers_scan_id', 'registers', ['scan_id'], unique=False)
    op.create_table(
        'storeys',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('storey_id', sa.String(length=32), nullable=False),
        sa.Column('index', sa.Integer(), nullable=False),
        sa.Column('elevation', sa.Float(), nullable=False),
        sa.Column('height', sa.Float(), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('job_id', 'storey_id', name='uq_storeys_job_storey'),
    )
    op.create_index('ix_storeys_scan_id', 'storeys', ['scan_id'], unique=False)
    op.create_table(
        'rooms',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('scan_id', sa.String(length=32), nullable=False),
        sa.Column('job_id', sa.String(length=32), nullable=False),
        sa.Column('room_id', sa.String(length=64), nullable=False),
        sa.Column('storey', sa.String(length=32), nullable=False),
        sa.Column('name', sa.String(length=256), nullable=False),
        sa.Column('polygon', sa.JSON(), nullable=False),
        sa.Column('area_m2', sa.Float(), nullable=False),
        sa.Column('height', sa.Float(), nullable=False),
        sa.ForeignKeyConstraint(['scan_id'], ['scans.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('job_id', 'room_id', name='uq_rooms_job_room'),
    )
    op.create_index('ix_rooms_scan_id', 'rooms', ['scan_id'], unique=False)
    with op.batch_alter_table('assets', schema=None) as batch_op:
        for name, type_ in _ASSET_COLUMNS:
            batch_op.add_column(sa.Column(name, type_, nullable=True))
        batch_op.create_index('ix_assets_job_storey_room', ['job_id', 'storey', 'room'], unique=False)
    with op.batch_alter_table('scans', schema=None) as batch_op:
        batch_op.add_column(sa.Column('register_token', sa.String(length=32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('scans', schema=None) as batch_op:
        batch_op.drop_column('register_token')
    with op.batch_alter_table('assets', schema=None) as batch_op:
        batch_op.drop_index('ix_assets_job_storey_room')
        for name, _ in reversed(_ASSET_COLUMNS):
            batch_op.drop_column(name)
    op.drop_index('ix_rooms_scan_id', table_name='rooms')
    op.drop_table('rooms')
    op.drop_index('ix_storeys_scan_id', table_name='storeys')
    op.drop_table('storeys')
    op.drop_index('ix_registers_scan_id', table_name='registers')
    op.drop_table('registers')
