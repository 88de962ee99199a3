#!/usr/bin/env bash
# TLS and mTLS on the real binaries: a throwaway CA signs a server and a client certificate;
# lidarcast-server requires client certificates (--tls_client_ca); lidarcast-client with the CA
# and its certificate gets SERVING, without a certificate or in plaintext it is refused.
# Usage: tls_test.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
command -v openssl >/dev/null || { echo "openssl not installed: skip"; exit 77; }
work=$(mktemp -d)
server=
cleanup() { [ -n "$server" ] && kill "$server" 2>/dev/null; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; tail -20 "$work/server.log"; exit 1; }
cd "$work"
openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=lidarcast-test-ca \
  -keyout ca.key -out ca.pem 2>/dev/null
for who in server client; do
  openssl req -newkey rsa:2048 -nodes -subj "/CN=$who" -keyout "$who.key" -out "$who.csr" 2>/dev/null
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' > "$who.ext"
  openssl x509 -req -in "$who.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -days 1 \
    -extfile "$who.ext" -out "$who.pem" 2>/dev/null
done
"$build/tools/lidarcast-model" init --network small --out small.lcm >/dev/null
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$build/server/lidarcast-server" --model small.lcm --address "127.0.0.1:$port" --metrics_port 0 \
  --threads 1 --tls_cert server.pem --tls_key server.key --tls_client_ca ca.pem > server.log 2>&1 &
server=$!
client=("$build/client/lidarcast-client" --target "127.0.0.1:$port" --deadline_ms 2000)
ok=0
for _ in $(seq 1 100); do
  if "${client[@]}" --health --tls_ca ca.pem --tls_cert client.pem --tls_key client.key \
      >/dev/null 2>&1; then ok=1; break; fi
  sleep 0.2
done
[ "$ok" = 1 ] || fail "mTLS client with a certificate was not served"
"${client[@]}" --health --tls_ca ca.pem --tls_cert client.pem --tls_key client.key | grep -q SERVING
if "${client[@]}" --health --tls_ca ca.pem >/dev/null 2>&1; then fail "a client without a certificate was served"; fi
if "${client[@]}" --health >/dev/null 2>&1; then fail "a plaintext client was served"; fi
echo "TLS/mTLS: OK"
