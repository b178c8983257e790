#!/usr/bin/env bash
# wingtunnel's one entry point for set-up. On a fresh machine:
#   ./dev.sh session   -> creates .venv/ (first time only) and runs the default closed-loop session
#   ./dev.sh test      -> creates .venv/ (first time only; with the secure dds binding, below) and runs ruff,
#                         mypy and the test suite
# Anything after the verb is passed on (e.g. ./dev.sh session --duration-s 5, ./dev.sh test -k bags).
#   ./dev.sh setup --secure -> also the dds backend's DDS Security: Debian's cyclonedds-dev (apt) and the
#                              cyclonedds 0.10.2 binding built against it in .venv/secure-site (docs/security.md)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$root/.venv"
core="$root/ros_ws/src/wingtunnel"
stamp="$venv/.wingtunnel-installed"

setup() {
    local want
    want="$(cat "$core/pyproject.toml" | sha256sum | cut -d' ' -f1)"
    if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
        return 0
    fi
    echo "wingtunnel: setting up $venv (first run only) ..." >&2
    if [[ ! -x "$venv/bin/python" ]]; then
        python3 -m venv "$venv"
    fi
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e "$core[dev]"
    echo "$want" > "$stamp"
}

secure_site="$venv/secure-site"

# The dds backend's secure mode: PyPI's cyclonedds wheel has no DDS Security plugins; Debian's libddsc 0.10.2
# has them, and the cyclonedds 0.10.2 sdist builds against it (CYCLONEDDS_HOME: a prefix whose include/, lib/
# and bin/ are Debian's). Installed beside the venv's own binding; secure dds processes put it first on
# PYTHONPATH (wingtunnel.security.session). Idempotent; ~30 s the first time.
setup_secure() {
    setup
    if compgen -G "$secure_site/cyclonedds/_clayer*.so" > /dev/null; then
        return 0
    fi
    if ! dpkg -s cyclonedds-dev > /dev/null 2>&1; then
        local sudo=""
        [[ "$(id -u)" != 0 ]] && sudo="sudo -n"  # never a password prompt: without root the tests skip
        echo "wingtunnel: installing Debian's cyclonedds-dev (DDS Security plugins) ..." >&2
        if ! $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q cyclonedds-dev > /dev/null; then
            echo "wingtunnel: error: could not install cyclonedds-dev with apt-get (root or password-less sudo" \
                 "needed; or install it yourself: apt-get install cyclonedds-dev)" >&2
            return 1
        fi
    fi
    local multiarch prefix
    multiarch="$(dirname "$(dpkg -L libddsc0debian | grep -m1 '/libddsc\.so\.')")"
    prefix="$venv/cyclonedds-debian"
    mkdir -p "$prefix"
    ln -sfn /usr/include "$prefix/include"
    ln -sfn "$multiarch" "$prefix/lib"
    ln -sfn /usr/bin "$prefix/bin"
    echo "wingtunnel: building the cyclonedds 0.10.2 binding against it ($secure_site) ..." >&2
    CYCLONEDDS_HOME="$prefix" "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
        --no-deps --no-binary cyclonedds --target "$secure_site" "cyclonedds==0.10.2"
}

verb="${1:-}"
[[ $# -gt 0 ]] && shift
case "$verb" in
    session)
        setup
        exec "$venv/bin/wingtunnel" session "$@"
        ;;
    test)
        # the security tests need the secure dds binding; without apt/root they skip and say so
        setup_secure || echo "wingtunnel: no secure dds binding: the secure dds tests will skip" >&2
        cd "$root"
        echo "== ruff"
        "$venv/bin/ruff" check ros_ws/src tests
        echo "== mypy"
        "$venv/bin/mypy"
        echo "== pytest"
        set +e
        "$venv/bin/python" -m pytest "$@"
        rc=$?
        set -e
        # pytest exits 5 when nothing was collected: that is a failure for us.
        exit "$rc"
        ;;
    setup)
        if [[ "${1:-}" == "--secure" ]]; then
            setup_secure
        else
            setup
        fi
        ;;
    *)
        echo "usage: ./dev.sh session [session options] | ./dev.sh test [pytest options] | ./dev.sh setup [--secure]" >&2
        exit 2
        ;;
esac
