#!/usr/bin/env bash
# The browser workbench for remote users: Debian's nginx in front of `workbench serve` (which
# stays on 127.0.0.1), with HTTPS and an HTTP basic-auth login; websockets pass through.
#
#   ./scripts/serve-remote.sh --port 8443 --user NAME --password-file FILE [--cert CRT --key KEY]
#
# Without --cert/--key a self-signed certificate is generated (browsers warn about it once).
# Everything nginx writes (config, pid, logs, temp files, the hashed password file) and the
# self-signed certificate stay in .workbench-state/remote/ of this checkout. The password is
# read from the first line of FILE and stored only hashed (SHA-512 crypt); it is never printed.
# $WORKBENCH_PYTHON, if set, is the Python that runs `-m workbench serve`; otherwise the
# checkout's .venv (set up as ./scripts/start.sh does). Ctrl-C or SIGTERM stops nginx and the
# workbench. Bad input: one line `error: <flag>: <what is wrong>`, exit 2, nothing started.
set -euo pipefail
# Paths in the flags are the caller's; the script works from the checkout (cd below).
SELF=$(realpath "$0")
ROOT=$(dirname "$(dirname "$SELF")")
USAGE="usage: ./scripts/serve-remote.sh --port 8443 --user NAME --password-file FILE [--cert CRT --key KEY]"
STATE=$ROOT/.workbench-state/remote

bad() {  # bad FLAG MESSAGE: the one line, exit 2 (the EXIT trap stops what was started)
  echo "error: $1: $2" >&2
  exit 2
}

port="" user="" password_file="" cert="" key=""
while [ $# -gt 0 ]; do
  flag=$1 value="" has_value=0
  case $flag in
    -h|--help) echo "$USAGE"; exit 0 ;;
    --*=*) value=${flag#*=}; flag=${flag%%=*}; has_value=1 ;;
  esac
  case $flag in
    --port|--user|--password-file|--cert|--key)
      if [ $has_value = 0 ]; then
        [ $# -ge 2 ] && [[ $2 != --* ]] || bad "$flag" "needs a value ($USAGE)"
        value=$2
        shift
      fi ;;
    *) bad "$flag" "unknown flag ($USAGE)" ;;
  esac
  shift
  case $flag in
    --port) port=$value ;;
    --user) user=$value ;;
    --password-file) password_file=$value ;;
    --cert) cert=$value ;;
    --key) key=$value ;;
  esac
done

[ -n "$port" ] || bad --port "required: the HTTPS port to serve on, e.g. 8443"
[[ $port =~ ^[0-9]{1,5}$ ]] && [ "$((10#$port))" -ge 1 ] && [ "$((10#$port))" -le 65535 ] \
  || bad --port "must be a whole number in [1, 65535], got '${port:0:40}'"
port=$((10#$port))
[ -n "$user" ] || bad --user "required: the login name"
[[ $user =~ ^[A-Za-z0-9._@-]{1,64}$ ]] \
  || bad --user "must be 1 to 64 of the characters A-Z a-z 0-9 . _ @ -"
[ -n "$password_file" ] || bad --password-file "required: a file whose first line is the password"
[ -f "$password_file" ] && [ -r "$password_file" ] \
  || bad --password-file "cannot read '$password_file' (no such readable file)"
password=""
IFS= read -r password < "$password_file" || true
password=${password%$'\r'}
[ -n "$password" ] || bad --password-file "'$password_file' is empty (its first line is the password)"
if [ -n "$cert" ] && [ -z "$key" ]; then bad --key "required with --cert (the certificate's private key)"; fi
if [ -z "$cert" ] && [ -n "$key" ]; then bad --cert "required with --key (the key's certificate)"; fi

missing=()
command -v openssl >/dev/null 2>&1 || missing+=(openssl)
NGINX=$(command -v nginx 2>/dev/null || echo /usr/sbin/nginx)
[ -x "$NGINX" ] || missing+=(nginx)
# openssl checks the certificate and key; without it they are checked once it is installed.
if [ -n "$cert" ] && command -v openssl >/dev/null 2>&1; then
  { [ -r "$cert" ] && openssl x509 -noout -in "$cert" 2>/dev/null; } \
    || bad --cert "cannot read '$cert' as a PEM certificate"
  { [ -r "$key" ] && openssl pkey -noout -passin pass: -in "$key" 2>/dev/null; } \
    || bad --key "cannot read '$key' as an unencrypted PEM private key"
  [ "$(openssl x509 -noout -pubkey -in "$cert")" = "$(openssl pkey -pubout -passin pass: -in "$key")" ] \
    || bad --key "'$key' is not the private key of the certificate '$cert'"
fi
password_file=$(realpath "$password_file")
if [ -n "$cert" ]; then cert=$(realpath "$cert") key=$(realpath "$key"); fi
cd "$ROOT"

# A busy port is refused before anything starts (nginx would fail the same way later).
port_free() {
  python3 - "$1" <<'EOF' 2>/dev/null
import socket, sys
for family, addr in ((socket.AF_INET, "0.0.0.0"), (socket.AF_INET6, "::")):
    if family == socket.AF_INET6 and not socket.has_ipv6:
        continue
    s = socket.socket(family, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as nginx binds
    if family == socket.AF_INET6:
        s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
    try:
        s.bind((addr, int(sys.argv[1])))
    except OSError as exc:
        if family == socket.AF_INET6 and exc.errno == 99:  # no IPv6 address here
            continue
        sys.exit(1)
    finally:
        s.close()
EOF
}
if command -v python3 >/dev/null 2>&1 && ! port_free "$port"; then
  if [ "$port" -lt 1024 ] && [ "$(id -u)" != 0 ]; then
    bad --port "$port is below 1024: only root may listen on it (pick e.g. 8443)"
  fi
  bad --port "$port is busy (another program listens on it)"
fi

if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing Debian's ${missing[*]} (apt-get)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    exec "$SELF" --port "$port" --user "$user" --password-file "$password_file" \
      ${cert:+--cert "$cert" --key "$key"}
  fi
  bad nginx "not installed: install Debian's ${missing[*]} (sudo apt-get install ${missing[*]}), or run this as root once"
fi

RUN=$STATE/$port
mkdir -p "$RUN/tmp" 2>/dev/null && [ -w "$RUN" ] \
  || bad "state folder" "cannot write $RUN"
rm -f "$RUN/nginx.pid"  # a stale one (a run that was killed): this port was free above

# Run as root (for port 443 or a root-only key), only nginx's master stays root: its workers,
# which answer requests and read the password file on each one, run as the checkout's owner
# (nobody when that is root), and so does the workbench (unless the owner is root).
worker_user="" worker_group="" run_as=()
if [ "$(id -u)" = 0 ]; then
  worker_user=$(stat -c %U .)
  if [ "$worker_user" != root ]; then
    run_as=(env "HOME=$(getent passwd "$worker_user" | cut -d: -f6)"
            setpriv --reuid "$worker_user" --regid "$(id -g "$worker_user")" --init-groups)
  else
    worker_user=nobody
  fi
  worker_group=$(id -gn "$worker_user")
fi

umask 077
hashed=$(printf '%s\n' "$password" | openssl passwd -6 -stdin)
unset password
printf '%s:%s\n' "$user" "$hashed" > "$RUN/htpasswd.new"
if [ -n "$worker_user" ]; then
  chown "$worker_user" "$RUN/htpasswd.new"
  runuser -u "$worker_user" -- test -r "$RUN/htpasswd.new" \
    || bad "state folder" "nginx's workers (user $worker_user) cannot reach $RUN: run as a normal user, or from a checkout others may enter"
fi
mv -f "$RUN/htpasswd.new" "$RUN/htpasswd"

host=$(hostname -f 2>/dev/null || hostname)
self_signed=0
if [ -z "$cert" ]; then
  # One certificate per checkout, kept across runs (a browser's accepted warning stays valid)
  # and renewed a day before it expires.
  self_signed=1
  cert=$STATE/selfsigned.crt key=$STATE/selfsigned.key
  exec 9> "$STATE/selfsigned.lock"
  flock 9  # two runs on other ports may want it at once
  if ! openssl x509 -noout -checkend 86400 -in "$cert" >/dev/null 2>&1 || [ ! -s "$key" ]; then
    openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj "/CN=$host" \
      -addext "subjectAltName=DNS:$host,DNS:localhost,IP:127.0.0.1" \
      -keyout "$RUN/selfsigned.key" -out "$RUN/selfsigned.crt" >/dev/null 2>&1 \
      || bad "certificate" "openssl could not make a self-signed certificate"
    mv -f "$RUN/selfsigned.key" "$key"
    mv -f "$RUN/selfsigned.crt" "$cert"
  fi
  exec 9>&-
fi

if [ -n "${WORKBENCH_PYTHON:-}" ]; then
  python=$WORKBENCH_PYTHON
else
  . scripts/venv.sh
  ensure_venv .
  python=$PWD/.venv/bin/python
fi

# Each child runs in its own session (setsid): a terminal's Ctrl-C reaches this script only,
# and stopping a child's process group also ends what it started (the engine's workers).
workbench_pid="" nginx_pid="" stopped=0
stop_group() {  # stop_group PID: SIGTERM, up to 15 s to finish cleanly, then SIGKILL its group
  local pid=$1 i
  [ -n "$pid" ] || return 0
  for i in $(seq 150); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL -- "-$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}
cleanup() {
  trap - EXIT INT TERM HUP
  [ -z "$nginx_pid" ] || kill -TERM "$nginx_pid" 2>/dev/null || true
  [ -z "$workbench_pid" ] || kill -TERM "$workbench_pid" 2>/dev/null || true
  stop_group "$nginx_pid"
  stop_group "$workbench_pid"
  rm -f "$RUN/nginx.pid"
}
trap cleanup EXIT
trap 'stopped=1' INT TERM HUP

setsid "${run_as[@]}" "$python" -m workbench serve --host 127.0.0.1 --port 0 \
  > "$RUN/workbench.log" 2>&1 < /dev/null &
workbench_pid=$!
inner=""
until inner=$(grep -o -m 1 'appendage workbench: http://127\.0\.0\.1:[0-9]*' "$RUN/workbench.log"); do
  [ $stopped = 0 ] || exit 0
  if ! kill -0 "$workbench_pid" 2>/dev/null; then
    echo "error: workbench: it stopped before serving: $(tail -n 1 "$RUN/workbench.log") (log: $RUN/workbench.log)" >&2
    exit 1
  fi
  sleep 0.1
done
inner_port=${inner##*:}

listen6=""
[ ! -e /proc/net/if_inet6 ] || listen6="listen [::]:$port ssl;"
cat > "$RUN/nginx.conf" <<EOF
# Written by scripts/serve-remote.sh for this run; rewritten on the next one.
daemon off;
master_process on;
worker_processes 1;
pid $RUN/nginx.pid;
error_log $RUN/error.log warn;
${worker_user:+user $worker_user $worker_group;}
events { worker_connections 1024; }
http {
    access_log $RUN/access.log;
    client_body_temp_path $RUN/tmp/body;
    proxy_temp_path $RUN/tmp/proxy;
    fastcgi_temp_path $RUN/tmp/fastcgi;
    uwsgi_temp_path $RUN/tmp/uwsgi;
    scgi_temp_path $RUN/tmp/scgi;
    server_tokens off;
    map \$http_upgrade \$connection_upgrade { default upgrade; '' close; }
    server {
        listen $port ssl;
        $listen6
        server_name _;
        ssl_certificate $cert;
        ssl_certificate_key $key;
        ssl_protocols TLSv1.2 TLSv1.3;
        # plain HTTP on the HTTPS port: send the browser to https://
        error_page 497 =301 https://\$host:\$server_port\$request_uri;
        # the login guards the page and the websocket upgrade alike
        auth_basic "appendage workbench";
        auth_basic_user_file $RUN/htpasswd;
        client_max_body_size 2m;
        location / {
            proxy_pass http://127.0.0.1:$inner_port;
            proxy_http_version 1.1;
            proxy_set_header Upgrade \$http_upgrade;
            proxy_set_header Connection \$connection_upgrade;
            proxy_set_header Host \$host;
            proxy_set_header X-Forwarded-For \$proxy_add_x_forwarded_for;
            proxy_set_header X-Forwarded-Proto https;
            proxy_set_header Authorization "";
            proxy_buffering off;
            # a browser session's websocket stays open for as long as the page does
            proxy_read_timeout 1d;
            proxy_send_timeout 1d;
        }
    }
}
EOF

: > "$RUN/error.log"
setsid "$NGINX" -p "$RUN/" -e "$RUN/error.log" -c "$RUN/nginx.conf" \
  > "$RUN/nginx.out" 2>&1 < /dev/null &
nginx_pid=$!
# nginx writes its pid file once it listens.
until [ "$(cat "$RUN/nginx.pid" 2>/dev/null)" = "$nginx_pid" ]; do
  [ $stopped = 0 ] || exit 0
  if ! kill -0 "$nginx_pid" 2>/dev/null; then
    if grep -q "Address already in use" "$RUN/nginx.out" "$RUN/error.log" 2>/dev/null; then
      bad --port "$port is busy (another program listens on it)"
    fi
    echo "error: nginx: it did not start: $(grep -h emerg "$RUN/nginx.out" "$RUN/error.log" 2>/dev/null | tail -n 1) (log: $RUN/error.log)" >&2
    exit 1
  fi
  sleep 0.1
done

echo "appendage workbench, remote: https://$host:$port/  (login: $user; nginx → workbench on http://127.0.0.1:$inner_port; Ctrl-C stops)"
if [ $self_signed = 1 ]; then
  echo "note: the certificate is self-signed ($cert): the browser warns once — check the address and accept it, or pass --cert/--key (README: Remote access)"
fi
echo "logs: $RUN/" >&2

while :; do
  wait -n "$workbench_pid" "$nginx_pid" || true
  [ $stopped = 0 ] || exit 0
  for name in workbench nginx; do
    pid_var=${name}_pid
    if ! kill -0 "${!pid_var}" 2>/dev/null; then
      echo "error: $name: it stopped on its own (logs: $RUN/); stopping the rest" >&2
      exit 1
    fi
  done
done
