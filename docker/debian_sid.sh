#!/usr/bin/env bash
# gsh-fem on Debian sid's own dolfinx (python3-dolfinx 0.11, OpenMPI), without Docker: a sid
# root file system made with mmdebstrap, the repository copied in as a clean clone, then the
# README's two commands (./dev.sh demo && ./dev.sh test) run inside it with chroot.
#
#   sudo docker/debian_sid.sh                       # root fs in /srv/sid, run as root
#   sudo docker/debian_sid.sh --user                # ... and again as a non-root user
#   sudo docker/debian_sid.sh --rootfs /tmp/sid --rebuild -- -m fast
#
# Options:
#   --rootfs DIR    where the root file system lives (default /srv/sid); reused when it is
#                   already there (missing packages are added), built otherwise
#   --rebuild       delete DIR and build it again
#   --mirror URL    Debian mirror (default $SID_MIRROR or http://deb.debian.org/debian)
#   --repo PATH     repository to clone (default: the one holding this script); its HEAD
#                   commit is copied, uncommitted changes are not
#   --user          after the root run, run the two commands as the non-root user 'gsh'
#   --user-only     only the non-root run
#   --no-run        build/refresh the root fs and copy the clone, run nothing
#   --timeout SEC   limit for each of demo and test (default 3600 s): a hang ends, it does not
#                   block forever
#   -- ARGS...      passed on to ./dev.sh test (e.g. -- -m fast, -- -x tests/test_mpi.py)
#
# Needs root (mmdebstrap, chroot, mounts) and mmdebstrap (apt-get install mmdebstrap). The mounts
# (/proc, /sys, /dev, /dev/pts, a private /dev/shm) are removed on exit, however it exits.
# OpenMPI's mpirun refuses to run as root unless OMPI_ALLOW_RUN_AS_ROOT=1 and
# OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 are set: the root run sets them, the non-root run does not.
set -euo pipefail

say() { printf '[debian_sid] %s\n' "$*" >&2; }
die() { say "error: $*"; exit 2; }

# --- options -------------------------------------------------------------------------------
ROOTFS=/srv/sid
MIRROR=${SID_MIRROR:-http://deb.debian.org/debian}
REPO=$(cd "$(dirname "$0")/.." && pwd)
REBUILD=0 AS_ROOT=1 AS_USER=0 RUN=1 LIMIT=3600
TEST_ARGS=()
while [ $# -gt 0 ]; do
    case "$1" in
        --rootfs) ROOTFS=${2:?--rootfs needs a directory}; shift 2 ;;
        --mirror) MIRROR=${2:?--mirror needs a URL}; shift 2 ;;
        --repo) REPO=${2:?--repo needs a path}; shift 2 ;;
        --rebuild) REBUILD=1; shift ;;
        --user) AS_USER=1; shift ;;
        --user-only) AS_USER=1 AS_ROOT=0; shift ;;
        --no-run) RUN=0; shift ;;
        --timeout) LIMIT=${2:?--timeout needs seconds}; shift 2 ;;
        --) shift; TEST_ARGS=("$@"); break ;;
        -h | --help) awk 'NR > 1 && !/^#/ {exit} NR > 1 {sub(/^# ?/, ""); print}' "$0"; exit 0 ;;
        *) die "unknown option '$1' (--help lists them)" ;;
    esac
done

# --- checks before anything is changed -----------------------------------------------------
[ "$(id -u)" -eq 0 ] || die "run as root (sudo $0 ...): mmdebstrap, chroot and the mounts need it"
command -v chroot >/dev/null || die "chroot not found (coreutils)"
git -C "$REPO" rev-parse --git-dir >/dev/null 2>&1 || die "'$REPO' is not a git repository (--repo)"
case "$ROOTFS" in /|/usr|/etc|/home|/root|"") die "refusing --rootfs '$ROOTFS'" ;; esac
ROOTFS=$(realpath -m "$ROOTFS")
COMMIT=$(git -C "$REPO" rev-parse HEAD)
[ -z "$(git -C "$REPO" status --porcelain --untracked-files=no)" ] ||
    say "note: $REPO has uncommitted changes; only commit ${COMMIT:0:12} is copied"

# The packages: Debian's dolfinx (it brings PETSc, MUMPS, OpenMPI, mpi4py, ffcx, python3-dev),
# venv (with pip's wheel) for .venv/, gcc for the forms dolfinx compiles, git (the scenes
# record the commit), and the X/GL client libraries that the gmsh and VTK (pyvista) wheels load
# even off-screen; passwd (useradd) for the non-root user.
PACKAGES=(python3-dolfinx python3-venv gcc git ca-certificates passwd
          libglu1-mesa libxcursor1 libxft2 libxinerama1 libgl1 libegl1 libxrender1)
# A frozen mirror's sid Release file can be past its Valid-Until date: apt must not refuse it
# (mmdebstrap also writes this into the root fs's apt configuration).
APT_OPT='Acquire::Check-Valid-Until "false"'

# --- mounts, undone on exit ----------------------------------------------------------------
MOUNTED=()  # in mount order; unmounted in reverse
mount_once() {  # mount_once TARGET MOUNT-ARGS...: skip a target that is already a mount point
    local target=$1; shift
    mkdir -p "$target"
    mountpoint -q "$target" && return 0
    mount "$@" "$target"
    MOUNTED+=("$target")
}
cleanup() {
    local rc=$? pids i
    # processes still running inside the root fs (the ranks of an mpirun that timeout ended):
    # stop them, or the mounts stay busy. (A shell of yours chrooted into $ROOTFS counts too.)
    pids=$(for p in /proc/[0-9]*; do
        [ "$(readlink "$p/root" 2>/dev/null)" = "$ROOTFS" ] && echo "${p#/proc/}"
    done || true)
    if [ -n "$pids" ]; then
        say "stopping processes left in $ROOTFS: ${pids//$'\n'/ }"
        kill -TERM $pids 2>/dev/null || true; sleep 2; kill -KILL $pids 2>/dev/null || true
    fi
    for ((i = ${#MOUNTED[@]} - 1; i >= 0; i--)); do
        umount "${MOUNTED[i]}" 2>/dev/null || umount -l "${MOUNTED[i]}" || say "could not unmount ${MOUNTED[i]}"
    done
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

mount_all() {
    mount_once "$ROOTFS/proc" -t proc proc
    mount_once "$ROOTFS/sys" --bind /sys
    mount_once "$ROOTFS/dev" --bind /dev
    mount_once "$ROOTFS/dev/pts" --bind /dev/pts
    mount_once "$ROOTFS/dev/shm" -t tmpfs -o mode=1777,nosuid,nodev shm  # OpenMPI's shared memory
    # local package folders named in the host's pip configuration (file:// indexes, find-links)
    local d
    for d in "${PIP_DIRS[@]}"; do
        mount_once "$ROOTFS$d" --bind "$d"
        mount -o remount,bind,ro "$ROOTFS$d"
    done
}

# in_root USER CMD: run CMD (a bash string) in the root fs as USER, with a clean environment
# (plus the host's pip, CA and proxy variables); OpenMPI's run-as-root switches only for root.
in_root() {
    local user=$1 cmd=$2 home=/root envs=()
    [ "$user" = root ] || home=/home/$user
    envs=(HOME="$home" USER="$user" PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 TERM=dumb)
    [ "$user" = root ] && envs+=(OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1)
    local v
    for v in $(compgen -e); do
        case "$v" in
            PIP_* | http_proxy | https_proxy | no_proxy | HTTP_PROXY | HTTPS_PROXY | NO_PROXY) envs+=("$v=${!v}") ;;
        esac
    done
    # certificates: the root fs's own bundle, which holds the host's local CAs (copied below)
    envs+=(SSL_CERT_FILE=/etc/ssl/certs/ca-certificates.crt REQUESTS_CA_BUNDLE=/etc/ssl/certs/ca-certificates.crt
           PIP_CERT=/etc/ssl/certs/ca-certificates.crt)
    chroot --userspec="$user:$user" "$ROOTFS" /usr/bin/env -i "${envs[@]}" bash -c "$cmd" </dev/null
}

# --- the host's pip configuration: files, and the local folders they name ------------------
PIP_FILES=()
for f in /etc/pip.conf /etc/xdg/pip/pip.conf /etc/xdg/pip/constraints.txt "$HOME/.config/pip/pip.conf" "$HOME/.pip/pip.conf"; do
    [ -f "$f" ] && PIP_FILES+=("$f")
done
PIP_DIRS=()
if command -v python3 >/dev/null && python3 -m pip --version >/dev/null 2>&1; then
    while IFS= read -r d; do PIP_DIRS+=("$d"); done < <(
        python3 -m pip config list 2>/dev/null | python3 -c '
import os, re, sys
seen = set()
for line in sys.stdin:
    value = line.split("=", 1)[1].strip().strip("\x27\"") if "=" in line else ""
    for tok in re.split(r"\s+", value):
        path = tok[len("file://"):] if tok.startswith("file://") else tok
        path = os.path.normpath(path)
        if path.startswith("/") and not path.startswith("/etc/") and os.path.isdir(path):
            # an index .../simple: its parent (its pages link to the files beside it)
            top = os.path.dirname(path) if os.path.basename(path) == "simple" else path
            if top not in seen and top != "/":
                seen.add(top)
                print(top)
')
fi

# --- 1. the root file system ---------------------------------------------------------------
if [ "$REBUILD" = 1 ] && [ -d "$ROOTFS" ]; then
    for m in "$ROOTFS"/proc "$ROOTFS"/sys "$ROOTFS"/dev/shm "$ROOTFS"/dev/pts "$ROOTFS"/dev; do
        mountpoint -q "$m" && die "$m is mounted (another run?): unmount it before --rebuild"
    done
    say "removing $ROOTFS (--rebuild)"
    rm -rf --one-file-system "$ROOTFS"
fi
if [ ! -x "$ROOTFS/usr/bin/apt-get" ]; then
    command -v mmdebstrap >/dev/null ||
        die "mmdebstrap not found: install it (apt-get install mmdebstrap) or point --rootfs at a built root fs"
    [ ! -e "$ROOTFS" ] || [ -z "$(ls -A "$ROOTFS")" ] || die "$ROOTFS exists and is not a root fs: remove it or use --rebuild"
    say "building the sid root fs in $ROOTFS from $MIRROR (a few minutes, ~2.5 GB)"
    start=$SECONDS
    mmdebstrap --variant=apt --aptopt="$APT_OPT" --include="$(IFS=,; echo "${PACKAGES[*]}")" \
        sid "$ROOTFS" "$MIRROR"
    say "root fs built in $((SECONDS - start)) s"
else
    say "reusing the root fs in $ROOTFS"
fi
grep -q '^ID=debian' "$ROOTFS/etc/os-release" 2>/dev/null || die "$ROOTFS does not hold a Debian root fs"

# name resolution and the host's CAs (a proxy's or a company's root certificate)
cp -L /etc/resolv.conf "$ROOTFS/etc/resolv.conf" 2>/dev/null || true
mkdir -p "$ROOTFS/usr/local/share/ca-certificates"
for c in /usr/local/share/ca-certificates/*.crt; do [ -f "$c" ] && cp "$c" "$ROOTFS/usr/local/share/ca-certificates/"; done
# pip's configuration (index, find-links, cert, constraints) at the same paths
for f in "${PIP_FILES[@]}"; do
    case "$f" in
        "$HOME"/*) dest="$ROOTFS/root/${f#"$HOME"/}" ;;
        *) dest="$ROOTFS$f" ;;
    esac
    mkdir -p "$(dirname "$dest")"; cp "$f" "$dest"
done
mount_all

# packages a reused root fs lacks (a fresh one has them all)
missing=()
for p in "${PACKAGES[@]}"; do
    chroot "$ROOTFS" /usr/bin/dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing ${missing[*]}"
    in_root root "apt-get -o Acquire::Check-Valid-Until=false update -q &&
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q ${missing[*]}"
fi
in_root root "update-ca-certificates >/dev/null"
in_root root 'python3 -c "import dolfinx; print(\"[debian_sid] dolfinx\", dolfinx.__version__, \"from\", dolfinx.__file__)"' >&2

# --- 2. a clean clone of the repository ----------------------------------------------------
# root's copy in /gsh-fem; the non-root user's own copy in its home (each builds its .venv/)
ids_of() {  # ids_of USER: uid:gid as the root fs knows them (the host may have no such user)
    echo "$(chroot "$ROOTFS" /usr/bin/id -u "$1"):$(chroot "$ROOTFS" /usr/bin/id -g "$1")"
}
clone_into() {  # clone_into DIR USER
    rm -rf --one-file-system "$1"
    git clone -q --no-hardlinks "$REPO" "$1"
    git -C "$1" -c advice.detachedHead=false checkout -q "$COMMIT"
    chown -R "$(ids_of "$2")" "$1"
}
if [ "$AS_ROOT" = 1 ]; then
    clone_into "$ROOTFS/gsh-fem" root
fi
if [ "$AS_USER" = 1 ]; then
    chroot "$ROOTFS" /usr/bin/id gsh >/dev/null 2>&1 || chroot "$ROOTFS" /usr/sbin/useradd -m -s /bin/bash gsh
    mkdir -p "$ROOTFS/home/gsh/.config/pip"
    [ -f "$HOME/.config/pip/pip.conf" ] && cp "$HOME/.config/pip/pip.conf" "$ROOTFS/home/gsh/.config/pip/"
    chown -R "$(ids_of gsh)" "$ROOTFS/home/gsh/.config"
    clone_into "$ROOTFS/home/gsh/gsh-fem" gsh
fi
say "commit $(git -C "$REPO" log -1 --format='%h %s' "$COMMIT")"
[ "$RUN" = 1 ] || { say "--no-run: done"; exit 0; }

# --- 3. the README's two commands ----------------------------------------------------------
quoted=""
[ ${#TEST_ARGS[@]} -eq 0 ] || quoted=$(printf ' %q' "${TEST_ARGS[@]}")
status=0
run_as() {  # run_as USER DIR
    local t0=$SECONDS rc=0
    say "as $1 in $2: ./dev.sh demo && ./dev.sh test${quoted}"
    in_root "$1" "cd $2 && timeout $LIMIT ./dev.sh demo && timeout $LIMIT ./dev.sh test${quoted}" || rc=$?
    [ "$rc" = 124 ] && say "as $1: a command ran past --timeout $LIMIT s (a hang?)"
    say "as $1: exit code $rc after $((SECONDS - t0)) s"
    [ "$rc" = 0 ] || status=1
}
[ "$AS_ROOT" = 1 ] && run_as root /gsh-fem
[ "$AS_USER" = 1 ] && run_as gsh /home/gsh/gsh-fem
exit "$status"
