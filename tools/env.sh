# Sourced by the tools: VENV_SETUP DIR REQUIREMENTS makes DIR a venv with exactly those pins.
PY=${PYTHON:-$(command -v python3.11 || true)}
if [ -z "$PY" ]; then
    echo "Python 3.11 is needed (the bpy 5.0 and 4.2 wheels are built for it)" >&2
    exit 2
fi

venv_setup() {  # venv_setup DIR REQUIREMENTS
    if [ ! -x "$1/bin/python" ] || ! cmp -s "$2" "$1/.requirements"; then
        rm -rf "$1"
        "$PY" -m venv "$1"
        "$1/bin/python" -m pip install --quiet --disable-pip-version-check -r "$2"
        cp "$2" "$1/.requirements"
    fi
}
