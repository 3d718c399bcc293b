# shellcheck shell=bash
# Set up and enter the project environment.  Source it:  . scripts/env.sh
#
# - creates .venv (Python 3.11) from requirements.lock, or reuses it;
# - installs every package under src/ in editable mode and registers its ament resource marker and
#   package.xml under .venv/share/ (pip's editable installs leave setup.py's data_files out);
# - a stamp file (.venv/.tf-setup-stamp) holds a hash of requirements.lock and of every src/* packaging
#   file, so a set-up that is already done costs one hash and no pip;
# - exports AMENT_PREFIX_PATH, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_DOMAIN_ID (if unset),
#   PYTHONUNBUFFERED=1 and puts .venv/bin first on PATH.
#
# Variables: TF_PYTHON (interpreter that makes the venv, default python3.11 or python3),
# TF_VENV (venv directory, default <repo>/.venv).

tf_env_main() {
    local root venv py stamp want have
    root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)" || return 1
    venv="${TF_VENV:-$root/.venv}"
    stamp="$venv/.tf-setup-stamp"

    # Hash of everything that decides what the venv holds. ${root}/src/*/ lists the packages in order.
    want="$(
        cd "$root" &&
            cat requirements.lock scripts/env.sh \
                $(ls -d src/*/setup.py src/*/setup.cfg src/*/package.xml src/*/pyproject.toml \
                    src/*/resource/* 2>/dev/null) | sha256sum | cut -d' ' -f1
    )" || return 1
    have="$(cat "$stamp" 2>/dev/null || true)"

    if [ "$want" != "$have" ] || [ ! -x "$venv/bin/python" ]; then
        tf_env_install "$root" "$venv" || return 1
        echo "$want" >"$stamp"
    fi

    export VIRTUAL_ENV="$venv"
    case ":$PATH:" in
        *":$venv/bin:"*) ;;
        *) export PATH="$venv/bin:$PATH" ;;
    esac
    export AMENT_PREFIX_PATH="$venv"
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    if [ -z "${ROS_DOMAIN_ID:-}" ]; then
        # Stable per checkout (so nodes started from two shells of one checkout meet), 1..100.
        ROS_DOMAIN_ID=$(($(printf '%s' "$root" | cksum | cut -d' ' -f1) % 100 + 1))
        export ROS_DOMAIN_ID
    fi
    export PYTHONUNBUFFERED=1
    export TF_ROOT="$root"
}

tf_env_install() {
    local root="$1" venv="$2" py log pkgs d
    log="$(mktemp "${TMPDIR:-/tmp}/tf-setup.XXXXXX.log")" || return 1
    if [ ! -x "$venv/bin/python" ]; then
        py="${TF_PYTHON:-}"
        if [ -z "$py" ]; then
            if command -v python3.11 >/dev/null 2>&1; then py=python3.11; else py=python3; fi
        fi
        if ! "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
            echo "env.sh: $py is not Python 3.11 (the ROS 2 Jazzy wheels are built for 3.11)." >&2
            echo "env.sh: set TF_PYTHON to a Python 3.11 interpreter." >&2
            return 1
        fi
        echo "env.sh: creating $venv with $("$py" --version 2>&1)"
        "$py" -m venv "$venv" || return 1
    fi
    echo "env.sh: installing requirements.lock into $venv (log: $log)"
    if ! "$venv/bin/python" -m pip install --disable-pip-version-check -r "$root/requirements.lock" \
        >"$log" 2>&1; then
        tail -n 40 "$log" >&2
        echo "env.sh: pip install -r requirements.lock failed; full log: $log" >&2
        return 1
    fi
    pkgs=()
    for d in "$root"/src/*/; do
        if [ -f "$d/setup.py" ] || [ -f "$d/pyproject.toml" ]; then pkgs+=(-e "${d%/}"); fi
    done
    echo "env.sh: installing $((${#pkgs[@]} / 2)) src/ packages in editable mode"
    # No build isolation: the pinned setuptools of the lock builds them, without a download per package.
    if ! "$venv/bin/python" -m pip install --disable-pip-version-check --no-build-isolation --no-deps \
        "${pkgs[@]}" >>"$log" 2>&1; then
        tail -n 40 "$log" >&2
        echo "env.sh: editable install of src/ failed; full log: $log" >&2
        return 1
    fi
    tf_env_register_ament "$root" "$venv" || return 1
    rm -f "$log"
}

# Editable installs do not copy setup.py's data_files, so ament_index would not see our packages.
# Put what those data_files hold in place: the resource marker and package.xml of each ament package.
tf_env_register_ament() {
    local root="$1" venv="$2" d pkg index="$venv/share/ament_index/resource_index/packages"
    mkdir -p "$index" || return 1
    for d in "$root"/src/*/; do
        pkg="$(basename "$d")"
        [ -f "$d/package.xml" ] && [ -f "$d/resource/$pkg" ] || continue
        cp "$d/resource/$pkg" "$index/$pkg" || return 1
        mkdir -p "$venv/share/$pkg" && cp "$d/package.xml" "$venv/share/$pkg/package.xml" || return 1
    done
}

tf_env_main
tf_env_status=$?
unset -f tf_env_main tf_env_install tf_env_register_ament
if [ "$tf_env_status" -ne 0 ]; then
    echo "env.sh: set-up failed" >&2
    unset tf_env_status
    return 1 2>/dev/null || exit 1
fi
unset tf_env_status
