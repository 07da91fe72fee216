# Sourced by the tools. VENV_SETUP DIR REQUIREMENTS [PYTHON] makes DIR a venv with exactly those pins
# (kept as it is when it already has them).
find_python() {  # find_python 3.11 -> a python of that version that runs, or nothing
    local candidates=("python$1")
    if command -v pyenv >/dev/null 2>&1; then
        candidates+=($(ls -d "$(pyenv root)"/versions/"$1".*/bin/python 2>/dev/null | sort -V -r))
    fi
    for py in "${candidates[@]}"; do
        if "$py" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$1'.split('.'))))" \
                >/dev/null 2>&1; then
            command -v "$py"
            return
        fi
    done
}

PY=${PYTHON:-$(find_python 3.11)}
if [ -z "$PY" ]; then
    echo "Python 3.11 is needed (the bpy 4.2-5.0 wheels are built for it)" >&2
    exit 2
fi

venv_setup() {  # venv_setup DIR REQUIREMENTS [PYTHON]
    local py=${3:-$PY}
    if [ ! -x "$1/bin/python" ] || ! cmp -s "$2" "$1/.requirements"; then
        rm -rf "$1"
        "$py" -m venv "$1"
        "$1/bin/python" -m pip install --quiet --disable-pip-version-check -r "$2"
        cp "$2" "$1/.requirements"
    fi
}
