#!/usr/bin/env bash
# Starts the local Redis and PostgreSQL the service tests talk to, when they are installed
# but not answering. Machines of this kind start both before a session; this is the fallback.
set -u
if ! (exec 3<>/dev/tcp/127.0.0.1/6379) 2>/dev/null; then
  if command -v redis-server >/dev/null; then
    echo "[services] starting redis" >&2
    redis-server --daemonize yes --bind 127.0.0.1 --port 6379 --save "" --appendonly no >/dev/null
    sleep 1
  else
    echo "[services] redis is not installed: service tests will fail" >&2
  fi
fi
if ! (exec 3<>/dev/tcp/127.0.0.1/5432) 2>/dev/null; then
  if command -v pg_ctlcluster >/dev/null; then
    echo "[services] starting postgresql" >&2
    pg_ctlcluster --skip-systemctl-redirect "$(ls /etc/postgresql | head -1)" main start || true
    sleep 2
  else
    echo "[services] postgresql is not installed: service tests will fail" >&2
  fi
fi
exit 0
