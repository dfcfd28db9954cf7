#!/bin/sh
# Like the official image: without a config file Redis starts in protected mode, which refuses
# every client that is not on loopback, i.e. every other container of the stack.
set -e
if [ "$1" = "redis-server" ]; then
    shift
    exec redis-server --protected-mode no "$@"
fi
exec "$@"
