# Source me (bash): regrasp_claim_domain, a ROS domain no other regrasp graph on this
# machine uses.
#
# A graph holds its domain N by an flock on $REGRASP_DOMAIN_DIR/N.lock (default
# /tmp/regrasp-domains) for as long as any of its processes lives: the lock is taken on a
# file descriptor the graph's processes inherit, so it outlives a runner killed with -9
# while its nodes still run. The lock file holds the claiming pid. The Python side
# (regrasp_executive.core.domains, used by the tests and the benchmarks) takes the same
# locks. Domains 0..101 are the ones whose DDS ports are valid on Linux.
#
#   regrasp_claim_domain [--auto]
#     ROS_DOMAIN_ID set: take that domain; refused when another graph holds it, unless
#       the holder is one of our ancestors (who claimed it for us, e.g. model_object.sh).
#     unset: 0 (every shell's default, so `ros2` commands reach the graph) if free, else
#       the first free one of 1..101; --auto: never 0 (scripts that talk to their own graph).
REGRASP_DOMAIN_DIR=${REGRASP_DOMAIN_DIR:-/tmp/regrasp-domains}

_regrasp_domain_try() {  # $1 = domain; sets REGRASP_DOMAIN_FD on success
  local f="$REGRASP_DOMAIN_DIR/$1.lock" fd
  (umask 000; : >> "$f") 2>/dev/null || true
  exec {fd}<"$f" || return 1
  if flock -n "$fd"; then
    REGRASP_DOMAIN_FD=$fd
    echo "$$ $(date +%s) ${0##*/}" > "$f" 2>/dev/null || true
    return 0
  fi
  exec {fd}<&-
  return 1
}

_regrasp_is_ancestor() {  # $1 = pid
  local p=$$
  while [ -n "$p" ] && [ "$p" -gt 1 ]; do
    [ "$p" = "$1" ] && return 0
    p=$(sed 's/.*) //' "/proc/$p/stat" 2>/dev/null | cut -d' ' -f2) || return 1  # ppid (after the comm)
  done
  return 1
}

regrasp_claim_domain() {
  mkdir -p "$REGRASP_DOMAIN_DIR" 2>/dev/null && chmod 1777 "$REGRASP_DOMAIN_DIR" 2>/dev/null || true
  local id holder
  if [ -n "${ROS_DOMAIN_ID:-}" ]; then
    if ! [[ "$ROS_DOMAIN_ID" =~ ^[0-9]+$ ]] || [ "$ROS_DOMAIN_ID" -gt 101 ]; then
      echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID: not a domain in 0..101 (the range valid on Linux)" >&2; return 1
    fi
    _regrasp_domain_try "$ROS_DOMAIN_ID" && return 0
    holder=$(cut -d' ' -f1 "$REGRASP_DOMAIN_DIR/$ROS_DOMAIN_ID.lock" 2>/dev/null || true)
    if [ -n "$holder" ] && _regrasp_is_ancestor "$holder"; then return 0; fi
    echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID is in use by another regrasp graph (claimed by pid ${holder:-?});" \
         "unset ROS_DOMAIN_ID to get a free domain" >&2
    return 1
  fi
  local first=0
  [ "${1:-}" = --auto ] && first=1
  for id in $(seq "$first" 101); do
    if _regrasp_domain_try "$id"; then
      export ROS_DOMAIN_ID=$id
      [ "$id" != 0 ] && [ "$first" = 0 ] && echo "[domain] domain 0 is taken by another graph: this one runs in" \
        "ROS_DOMAIN_ID=$id (export it in the shells that talk to it)" >&2
      return 0
    fi
  done
  echo "no free ROS domain in $first..101 (every one is held under $REGRASP_DOMAIN_DIR)" >&2
  return 1
}
