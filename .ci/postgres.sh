# Sourced by .ci/run: starts a throw-away PostgreSQL server for the SQL-storage tests of hpo,
# exports its address as HPO_TEST_POSTGRES_URL, and stops it (removing its data) on exit.
# Installs PostgreSQL from Debian's packages when the machine has none.

pg_bin_dir() {
  local d
  d=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)
  if [ -n "$d" ] && [ -x "$d/initdb" ]; then echo "$d"; return; fi
  d=$(dirname "$(command -v initdb 2>/dev/null || echo /nonexistent/initdb)")
  if [ -x "$d/initdb" ]; then echo "$d"; fi
}

start_postgres() {
  local bin
  bin=$(pg_bin_dir)
  if [ -z "$bin" ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing PostgreSQL (Debian package)"
    apt-get update -q >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >/dev/null
    bin=$(pg_bin_dir)
  fi
  if [ -z "$bin" ]; then
    echo "PostgreSQL not found and not installable here: the PostgreSQL tests of hpo are skipped" >&2
    return 0
  fi
  PG_DIR=$(mktemp -d /tmp/hpo-postgres.XXXXXX)
  local as=()
  if [ "$(id -u)" = 0 ]; then
    # The server refuses to run as root.
    id postgres >/dev/null 2>&1 || useradd --system --no-create-home postgres
    chown postgres "$PG_DIR"
    as=(runuser -u postgres --)
  fi
  PG_PORT=${PG_PORT:-54329}
  "${as[@]}" "$bin/initdb" -D "$PG_DIR/data" -A trust -U hpo >"$PG_DIR/initdb.log" 2>&1
  "${as[@]}" "$bin/pg_ctl" -D "$PG_DIR/data" -l "$PG_DIR/server.log" -w \
    -o "-p $PG_PORT -k $PG_DIR -c listen_addresses=127.0.0.1" start >/dev/null || {
    echo "PostgreSQL did not start on port $PG_PORT (in use? set PG_PORT); its log:" >&2
    cat "$PG_DIR/server.log" >&2
    rm -rf "$PG_DIR"
    return 1
  }
  PG_STOP=("${as[@]}" "$bin/pg_ctl" -D "$PG_DIR/data" -m fast -w stop)
  trap stop_postgres EXIT
  "$bin/createdb" -h 127.0.0.1 -p "$PG_PORT" -U hpo hpo_test
  export HPO_TEST_POSTGRES_URL="postgresql://hpo@127.0.0.1:$PG_PORT/hpo_test"
  echo "== PostgreSQL $("$bin/postgres" --version | awk '{print $3}') at $HPO_TEST_POSTGRES_URL"
}

stop_postgres() {
  if [ -n "${PG_DIR:-}" ]; then
    "${PG_STOP[@]}" >/dev/null 2>&1 || true
    rm -rf "$PG_DIR"
    PG_DIR=
  fi
}
