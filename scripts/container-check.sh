#!/usr/bin/env bash
# Build the container image (Dockerfile) and run the daemon in it against a table, with a MAVLink flight sent
# from the host, checking what a ground station receives (docs/service.md §7). Needs podman and runc, and,
# to make the local Debian base the first time, debootstrap and root.
#
#   scripts/container-check.sh [--table FILE.h5] [--flight FILE.tlog] [--base IMAGE] [--image NAME]
#
#   --table   the table mounted read-only at /tables/bell206b3.h5 (default tables/bell206b3-quick.h5,
#             built with `tablegen build --grid quick` if missing: about 2 minutes)
#   --flight  the MAVLink flight to send (default: `tablegen simulate` of the seed's cyclic pull-up)
#   --base    the image to build on (default: a bookworm minbase root made by debootstrap with python3 and
#             its venv module, imported as localhost/qsam-base:bookworm and kept in the cache folder)
#   --image   the name of the image built (default localhost/qsam:check)
#
# Environment: QSAM_CONTAINER_CACHE (the cache folder; default ~/.cache/qsam-container), QSAM_DEBIAN_MIRROR
# (debootstrap's mirror; its default otherwise), QSAM_OCI_RUNTIME (default runc), PYTHON (the host's Python
# with the package's [service] extra; default .venv/bin/python). pip in the build uses the index and the CA
# bundle that pip on the host is configured with (PIP_INDEX_URL, PIP_EXTRA_INDEX_URL, PIP_TRUSTED_HOST,
# PIP_CERT, or `pip config`'s global.*; http(s) indexes only), else PyPI and the base's CAs.
#
# Exit 0: the image built, holds no tests, benches, repository or build caches, and the daemon in it gave the
# ground-station messages and stopped cleanly on SIGTERM; 1: a check failed; 2: a wrong argument; 77: this
# machine cannot run the check (no podman, no runc, or no debootstrap/root to make the base); it says why.
set -euo pipefail

REPO=$(cd "$(dirname "$0")/.." && pwd)
TABLE="" FLIGHT="" BASE="" IMAGE=localhost/qsam:check
BASE_IMAGE=localhost/qsam-base:bookworm
CACHE=${QSAM_CONTAINER_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/qsam-container}

say() { echo "container-check: $*" >&2; }
cannot() { say "cannot run here: $*"; exit 77; }
fail() { say "FAILED: $*"; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --table|--flight|--base|--image)
      [ $# -ge 2 ] && [ -n "$2" ] || { say "option $1: no value; expected $1 VALUE"; exit 2; }
      case "$1" in --table) TABLE=$2 ;; --flight) FLIGHT=$2 ;; --base) BASE=$2 ;; --image) IMAGE=$2 ;; esac
      shift 2 ;;
    -h|--help) sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) say "argument '$1': unknown; expected --table, --flight, --base or --image"; exit 2 ;;
  esac
done
for f in "$TABLE" "$FLIGHT"; do
  if [ -n "$f" ] && [ ! -f "$f" ]; then say "file '$f': not found; expected an existing file"; exit 2; fi
done

command -v podman >/dev/null || cannot "podman is not installed (Debian: apt-get install podman runc debootstrap)"
RUNTIME=${QSAM_OCI_RUNTIME:-$(command -v runc || true)}
[ -n "$RUNTIME" ] || { [ -x /usr/sbin/runc ] && RUNTIME=/usr/sbin/runc; } || true
[ -n "$RUNTIME" ] && [ -x "$RUNTIME" ] || cannot "runc is not installed (crun refuses hybrid cgroups)"
PY=${PYTHON:-$REPO/.venv/bin/python}
[ -x "$PY" ] || PY=$(command -v python3)
"$PY" -c "import pymavlink" 2>/dev/null || cannot "$PY has no pymavlink (pip install -e '.[service]')"

# podman here: runc with cgroupfs (crun refuses this kind of host's hybrid cgroups), the host's network, and
# explicit ulimits (the defaults podman asks for may be refused)
ENGINE="podman --runtime $RUNTIME --cgroup-manager=cgroupfs"
ULIMITS="--ulimit nofile=1024:1024 --ulimit nproc=1024:1024"

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

# 1. the base image: a bookworm minbase root with python3 (3.11) and venv, made once and cached
if [ -z "$BASE" ]; then
  BASE=$BASE_IMAGE
  if ! $ENGINE image exists "$BASE"; then
    tarball=$CACHE/bookworm-minbase-python3.tar
    if [ ! -s "$tarball" ]; then
      command -v debootstrap >/dev/null || cannot "debootstrap is not installed (needed once to make the base)"
      [ "$(id -u)" = 0 ] || cannot "making the base with debootstrap needs root"
      say "making the base: debootstrap --variant=minbase bookworm (a few minutes, once; cached in $CACHE)"
      mkdir -p "$CACHE"
      root=$CACHE/rootfs.partial
      rm -rf "$root"
      # shellcheck disable=SC2086  # the mirror, if given, is one word
      debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$root" \
        ${QSAM_DEBIAN_MIRROR:-} >"$CACHE/debootstrap.log" 2>&1 || fail "debootstrap (log: $CACHE/debootstrap.log)"
      rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/* "$root"/tmp/*
      tar --numeric-owner -C "$root" -cf "$tarball.partial" . && mv "$tarball.partial" "$tarball"
      rm -rf "$root"
    fi
    $ENGINE import --change 'CMD ["/bin/bash"]' "$tarball" "$BASE" >/dev/null
  fi
fi

# 2. the image, with the host's pip index (http(s) only: a local folder or file:// index is not in the build)
pip_setting() {  # the environment's value, else pip's configuration (global.<key>)
  local v=${!1:-} w out=""
  [ -n "$v" ] || v=$("$PY" -m pip config get "global.$2" 2>/dev/null || true)
  for w in $v; do
    case "$2:$w" in trusted-host:*|*:http://*|*:https://*) out="${out:+$out }$w" ;; esac
  done
  echo "$out"
}
BUILD_ARGS=(--build-arg "BASE=$BASE")
for kv in PIP_INDEX_URL:index-url PIP_EXTRA_INDEX_URL:extra-index-url PIP_TRUSTED_HOST:trusted-host; do
  val=$(pip_setting "${kv%%:*}" "${kv#*:}")
  if [ -n "$val" ]; then BUILD_ARGS+=(--build-arg "${kv%%:*}=$val"); say "pip in the build: the host's ${kv#*:}"; fi
done
cert=${PIP_CERT:-$("$PY" -m pip config get global.cert 2>/dev/null || true)}
if [ -n "$cert" ] && [ -f "$cert" ]; then
  BUILD_ARGS+=(--secret "id=pip_cert,src=$cert"); say "pip in the build: the host's cert (a build secret)"
fi
say "building $IMAGE on $BASE"
previous=$($ENGINE image inspect --format '{{.Id}}' "$IMAGE" 2>/dev/null || true)
# shellcheck disable=SC2086
$ENGINE build --network=host $ULIMITS "${BUILD_ARGS[@]}" -t "$IMAGE" -f "$REPO/Dockerfile" "$REPO" \
  >"$WORK/build.log" 2>&1 || { tail -30 "$WORK/build.log" >&2; fail "podman build (its last lines above)"; }
if [ -n "$previous" ] && [ "$previous" != "$($ENGINE image inspect --format '{{.Id}}' "$IMAGE")" ]; then
  $ENGINE rmi "$previous" >/dev/null 2>&1 || true  # the check's previous image, now untagged
fi

# 3. what the image holds: the non-root user, no repository, tests, benches, sources or pip caches
# shellcheck disable=SC2016,SC2086
contents=$($ENGINE run --rm --network=host $ULIMITS --user 0 --entrypoint /bin/sh "$IMAGE" -c '
  set -u
  found() { [ -n "$1" ] && echo "$2: $1"; }
  found "$(find / -xdev -name .git 2>/dev/null | head -3)" ".git"
  found "$(find / -xdev -type d -path "*/.cache/pip" 2>/dev/null | head -3)" "a pip cache"
  for d in /app/tests /app/bench /app/scripts /app/tables /src /app/build /root/.cache; do
    [ -e "$d" ] && echo "present: $d"; done
  rec=$(ls -d /opt/venv/lib/python3*/site-packages/qsam-*.dist-info 2>/dev/null | head -1)
  [ -n "$rec" ] || echo "no qsam-*.dist-info in /opt/venv"
  [ -n "$rec" ] && grep -E "^(tests|bench|scripts)/" "$rec/RECORD" | head -3 | sed "s/^/installed: /"
  found "$(find /opt/venv /app -type d \( -name tests -o -name bench \) 2>/dev/null | head -3)" "test or bench folders"
  ls /app | tr "\n" " " | sed "s/^/listing of \/app: /"; echo
  true')
echo "$contents" | sed 's/^/container-check: image: /' >&2
echo "$contents" | grep -E '^(present|installed|\.git|a pip cache|test or bench|no qsam)' >/dev/null && fail "the image holds the above"
user=$($ENGINE image inspect --format '{{.Config.User}}' "$IMAGE")
case "$user" in ""|root|0|0:*) fail "the image runs as '$user', expected a non-root user" ;; esac
# shellcheck disable=SC2086
$ENGINE run --rm --network=none $ULIMITS --entrypoint tablegen "$IMAGE" trim --airspeed-kt 75 --flight-path-deg 0 --json \
  >/dev/null || fail "tablegen trim in the image (the table builder)"

# 4. the table and the flight (on the host)
if [ -z "$TABLE" ]; then
  TABLE=$REPO/tables/bell206b3-quick.h5
  if [ ! -f "$TABLE" ]; then
    say "building the quick table: tablegen build --grid quick (about 2 minutes)"
    (cd "$REPO" && "$PY" -m tablegen.cli build --grid quick --out "$TABLE") || fail "tablegen build"
  fi
fi
chmod a+r "$TABLE"  # read by the image's non-root user
if [ -z "$FLIGHT" ]; then
  FLIGHT=$WORK/cyclic-climb-4425.tlog
  (cd "$REPO" && "$PY" -m tablegen.cli simulate --maneuver configs/maneuvers/cyclic-climb-4425.toml \
    --out "$FLIGHT" >/dev/null) || fail "tablegen simulate"
fi

# 5. the daemon in the container, the flight from the host, the ground station's messages, SIGTERM
say "running the daemon in $IMAGE with $(basename "$TABLE") and the flight $(basename "$FLIGHT")"
"$PY" "$REPO/scripts/container_flight.py" --engine "$ENGINE" --run-opts "$ULIMITS" --image "$IMAGE" \
  --table "$TABLE" --flight "$FLIGHT" --work "$WORK" || fail "the daemon in the container (above)"

size=$($ENGINE image inspect --format '{{.Size}}' "$IMAGE")
base_size=$($ENGINE image inspect --format '{{.Size}}' "$BASE")
echo "image $IMAGE: $((size / 1000000)) MB (its base $BASE: $((base_size / 1000000)) MB)"
echo "container-check: ok"
