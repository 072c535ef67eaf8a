#!/usr/bin/env bash
# ctest `install`: `cmake --install BUILD --prefix P` into a fresh prefix, then the installed
# programs alone: --version of both, the systemd unit naming P/bin/demd, a tiny `P/bin/demd run`,
# and `P/bin/demctl plot` of its result, which must find the plot script under P/share (no path of
# the build or source tree is compiled in). Exit 77 (skipped) when python3 cannot plot.
# Usage: tests/install_test.sh BUILD_DIR
set -euo pipefail
build=$1
work=$(mktemp -d /tmp/dem-install-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
fail() { echo "install test: $*" >&2; exit 1; }
for f in bin/demd bin/demctl share/tumbler_dem/dem_plot.py lib/systemd/system/demd.service; do
  [ -e "$prefix/$f" ] || fail "missing $prefix/$f (install log: $(cat "$work/install.log"))"
done
grep -qx "ExecStart=$prefix/bin/demd serve .*" "$prefix/lib/systemd/system/demd.service" ||
  grep -q "^ExecStart=$prefix/bin/demd serve" "$prefix/lib/systemd/system/demd.service" ||
  fail "demd.service does not run $prefix/bin/demd: $(grep ExecStart "$prefix/lib/systemd/system/demd.service")"
for p in demd demctl; do
  v=$("$prefix/bin/$p" --version)
  [[ $v =~ ^$p\ [0-9]+\.[0-9]+\.[0-9]+\ \(commit\ [0-9a-f]{7,}(-dirty)?\;|^$p\ [0-9]+\.[0-9]+\.[0-9]+\ \(commit\ unknown\; ]] ||
    fail "$p --version printed '$v'"
done
python=${DEMCTL_PYTHON:-/usr/bin/python3}
if ! "$python" -c 'import matplotlib, h5py' 2>/dev/null; then
  echo "install test: $python cannot import matplotlib and h5py; skipping the plot"; exit 77
fi
cat > "$work/spec.json" <<'JSON'
{"fill": 0.05, "roughness": 0, "rpm": 60, "d": 0.008, "settle_time": 0.05,
 "warmup_revolutions": 0, "sample_revolutions": 0.05, "threads": 1, "name": "install-test"}
JSON
(cd "$work" && env -u DEMCTL_PLOT_SCRIPT "$prefix/bin/demd" run --spec spec.json --out r.h5 \
   > demd.log 2>&1) || fail "demd run failed: $(tail -5 "$work/demd.log")"
cd / && env -u DEMCTL_PLOT_SCRIPT "$prefix/bin/demctl" plot "$work/r.h5" -o "$work/plots" \
  > "$work/plot.out" || fail "demctl plot failed"
n=0
for name in trajectories_top trajectories_side topography profiles compacity_x0 band; do
  png=$work/plots/$name.png
  [ "$(head -c 4 "$png" | od -An -c | tr -d ' ')" = "211PNG" ] || fail "$png is not a PNG"
  grep -qF "$png" "$work/plot.out" || fail "$png not printed"
  n=$((n + 1))
done
echo "install test: ok ($n figures from $prefix/bin/demctl plot)"
