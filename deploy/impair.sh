#!/bin/sh
# Network impairment of the link between the sites (compose profile "impairment").
#
# Runs in the central router's network namespace (network_mode: service:router) with
# CAP_NET_ADMIN and puts a netem queue on each of its interfaces, so every message that
# crosses between the sites is delayed (once on each direction's way out of the router),
# jittered and possibly lost. Removed again when the container stops.
#   IMPAIR_DELAY_MS (default 20), IMPAIR_JITTER_MS (default 0), IMPAIR_LOSS_PCT (default 0)
set -eu
delay="${IMPAIR_DELAY_MS:-20}"
jitter="${IMPAIR_JITTER_MS:-0}"
loss="${IMPAIR_LOSS_PCT:-0}"
devices=$(ls /sys/class/net | grep -v '^lo$')

clear() {
    for dev in $devices; do tc qdisc del dev "$dev" root 2>/dev/null || true; done
}
trap 'clear; exit 0' TERM INT

for dev in $devices; do
    tc qdisc replace dev "$dev" root netem delay "${delay}ms" "${jitter}ms" loss "${loss}%"
    echo "impairment on $dev: $(tc qdisc show dev "$dev" | head -n 1)"
done
echo "IMPAIRED"
while :; do
    sleep 3600 &
    wait $! || true
done
