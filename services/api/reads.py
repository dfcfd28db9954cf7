"""Database access of the hot read routes (the inventory list and one asset's details):
single read-only Core statements, in autocommit.

On PostgreSQL the app's lifespan opens an async engine (psycopg in its async mode) in the
server's event loop: a request then costs no hop to a worker thread, and no GIL hand-overs
between the loop and worker threads, which measured 0.4 ms of CPU per request and stretched
the latency tail. Elsewhere (SQLite in the embedded mode, or an app driven without its
lifespan, as a bare ``TestClient(app)`` does) the same statements run on a few worker
threads through the sync engine.

Neither pool pings each checkout: a read that finds its pooled connection dead (a database
restart) is retried once on a fresh one."""

from __future__ import annotations

import anyio
import anyio.to_thread
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.exc import DBAPIError

Query = tuple  # (statement, parameters)


def application_name(schema: str | None) -> str:
    """What the async read pool's connections call themselves in pg_stat_activity."""
    return f"splatscan-api-reads:{schema or 'public'}"[:63]


class ThreadReads:
    """The statements on at most ``threads`` worker threads at once (FIFO beyond that: dozens
    of threads contending for the GIL turn a few milliseconds of work into a long tail)."""

    def __init__(self, engine: Engine, threads: int = 2):
        self.engine = engine.execution_options(isolation_level="AUTOCOMMIT")
        self.limiter = anyio.CapacityLimiter(threads)

    def _fetch(self, queries) -> list[list]:
        for attempt in (0, 1):
            try:
                with self.engine.connect() as conn:
                    return [conn.execute(stmt, params).all() for stmt, params in queries]
            except DBAPIError as exc:
                if attempt or not exc.connection_invalidated:
                    raise
        raise AssertionError("unreachable")

    async def fetch(self, *queries: Query) -> list[list]:
        """The rows of each (statement, parameters), run in order on one connection."""
        return await anyio.to_thread.run_sync(self._fetch, queries, limiter=self.limiter)

    async def close(self) -> None:
        pass


class AsyncReads:
    """The statements on an async engine's pool of ``connections``. Requests queue for a
    connection in a FIFO limiter of the pool's size, not in the pool: the pool's asyncio queue
    lets a newcomer take a returned connection ahead of a woken waiter, which then queues
    again at the back (measured: p50 10 ms but p99 260 ms at 32 clients)."""

    def __init__(self, url: str, schema: str | None, connections: int = 4):
        from sqlalchemy.ext.asyncio import create_async_engine

        u = make_url(url)
        if u.get_backend_name() != "postgresql":
            raise ValueError(f"AsyncReads serves PostgreSQL only, not {u.get_backend_name()}")
        u = u.set(drivername="postgresql+psycopg")  # the driver with an async mode we ship
        # pg_stat_activity shows these connections as the API's inventory reads
        connect_args = {"application_name": application_name(schema)}
        if schema:
            connect_args["options"] = f"-csearch_path={schema}"
        self.engine = create_async_engine(u, connect_args=connect_args, pool_size=connections, max_overflow=0,
                                          pool_pre_ping=False, isolation_level="AUTOCOMMIT")
        self.limiter = anyio.CapacityLimiter(connections)

    async def fetch(self, *queries: Query) -> list[list]:
        """The rows of each (statement, parameters), run in order on one connection."""
        async with self.limiter:
            for attempt in (0, 1):
                try:
                    async with self.engine.connect() as conn:
                        return [(await conn.execute(stmt, params)).all() for stmt, params in queries]
                except DBAPIError as exc:
                    if attempt or not exc.connection_invalidated:
                        raise
        raise AssertionError("unreachable")

    async def close(self) -> None:
        await self.engine.dispose()
