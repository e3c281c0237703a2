#!/usr/bin/env bash
# Generates the omnisurf Zenoh TLS material into DIR (never commit DIR):
#   ca.pem / ca.key                   the deployment's own certificate authority
#   router.pem / router.key           the hub router's server certificate
#   <node>.pem / <node>.key           a client certificate per node of NODES, CN = the node
#                                     (mutual TLS: the router's access control matches it)
#
# Usage: deploy/make_certs.sh DIR [ROUTER_NAME ...]
#   ROUTER_NAME: extra DNS names or IP addresses the router is reached by (the name in the
#   clients' tls/<name>:7447 endpoint must be one of them); localhost and 127.0.0.1 always are.
# Environment: DAYS (validity, default 825), NODES (default "controller console bridge relay";
#   with `omnisurf deploy-config --console op1 --console op2` each console is its own node:
#   NODES="controller bridge relay console-op1 console-op2"). A run keeps DIR's CA and
#   reissues the router's certificate and those of NODES: add one console later with
#   NODES="console-op3" and the same ROUTER_NAMEs again.
set -euo pipefail

if [[ $# -lt 1 ]]; then
    echo "usage: $0 DIR [ROUTER_NAME ...]" >&2
    exit 2
fi
dir=$1
shift
days=${DAYS:-825}
nodes=${NODES:-controller console bridge relay}
openssl=${OPENSSL:-openssl}

for node in $nodes; do
    if [[ ! $node =~ ^[a-z0-9][a-z0-9-]*$ || $node == router ]]; then
        echo "$0: node '$node' in NODES: allowed a-z, 0-9 and '-' (not router)" >&2
        exit 2
    fi
done

mkdir -p "$dir"
umask 077

san="DNS:localhost,IP:127.0.0.1"
for name in "$@"; do
    if [[ $name =~ ^[0-9.]+$ || $name == *:* ]]; then
        san="$san,IP:$name"
    else
        san="$san,DNS:$name"
    fi
done

if [[ ! -s "$dir/ca.key" ]]; then
    "$openssl" req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
        -keyout "$dir/ca.key" -out "$dir/ca.pem" -days "$days" \
        -subj "/CN=omnisurf-ca" \
        -addext "basicConstraints=critical,CA:TRUE" \
        -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
fi

# issue NAME SAN EXTENDED_KEY_USAGE
issue() {
    local name=$1 alt=$2 eku=$3 ext
    ext=$(mktemp)
    printf '%s\n' \
        "basicConstraints=critical,CA:FALSE" \
        "keyUsage=critical,digitalSignature,keyEncipherment" \
        "extendedKeyUsage=$eku" \
        "subjectAltName=$alt" >"$ext"
    "$openssl" req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
        -keyout "$dir/$name.key" -out "$dir/$name.csr" -subj "/CN=$name" 2>/dev/null
    "$openssl" x509 -req -in "$dir/$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
        -CAcreateserial -out "$dir/$name.pem" -days "$days" -extfile "$ext" 2>/dev/null
    rm -f "$dir/$name.csr" "$ext"
}

issue router "$san" "serverAuth,clientAuth"
for node in $nodes; do
    issue "$node" "DNS:$node" "clientAuth,serverAuth"
done
rm -f "$dir/ca.srl"
chmod 644 "$dir"/*.pem
echo "certificates in $dir: ca.pem router.pem $(printf '%s.pem ' $nodes)(keys *.key: keep private)"
