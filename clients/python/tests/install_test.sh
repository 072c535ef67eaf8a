#!/usr/bin/env bash
# ctest `python_client_install`: the two offline installs of clients/python/README.md, each from a
# copy of clients/python, proto/ and client/plot/dem_compare.py (pip builds in the source folder; the checkout stays clean):
#   PYTHON -m pip install --no-build-isolation --no-index --target DIR clients/python
#   PYTHON -m venv --system-site-packages VENV && VENV/bin/pip install clients/python
# and, after each, an import of the installed package with its generated stubs.
# Usage: clients/python/tests/install_test.sh PYTHON SOURCE_DIR
set -euo pipefail
python=$1
src=$2
work=$(mktemp -d /tmp/tumbler-dem-install.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/tree/clients" "$work/tree/client/plot"
cp -r "$src/proto" "$work/tree/"
cp "$src/client/plot/dem_compare.py" "$work/tree/client/plot/"
cp -r "$src/clients/python" "$work/tree/clients/"
check='import tumbler_dem, sys
spec = tumbler_dem.build_spec(fill=0.3, rpm=15, d=0.004)
assert tumbler_dem.__file__.startswith(sys.argv[1]), tumbler_dem.__file__
assert spec.d == 0.004 and hasattr(tumbler_dem.client.dem_pb2_grpc, "DemServiceStub")
print("installed:", tumbler_dem.__file__)'

"$python" -m pip install -q --no-build-isolation --no-index --target "$work/target" \
  "$work/tree/clients/python"
(cd "$work" && PYTHONPATH="$work/target" "$python" -c "$check" "$work/target")

"$python" -m venv --system-site-packages "$work/venv"
"$work/venv/bin/pip" install -q --no-index "$work/tree/clients/python"
(cd "$work" && "$work/venv/bin/python" -c "$check" "$work/venv")
