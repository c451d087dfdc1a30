#!/bin/sh
# Makes the pictures docs/ and the README show (docs/img/*.png) from the simulator's scenarios,
# with the tool of build/host: the belt trick's 360 and 720 deg, the rolling ball's epicycles,
# gimbal lock. Run it after a change to qtrack plot or to those scenarios, and commit the result.
#   usage: tools/docs-plots.sh [QTRACK]
set -e
QT=${1:-build/host/host/qtrack}
[ -x "$QT" ] || { echo "docs-plots.sh: $QT not built (make build)" >&2; exit 1; }
QT=$(cd "$(dirname "$QT")" && pwd)/$(basename "$QT")
out=$(pwd)/docs/img
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for sc in belt360 belt720 rolling-ball gimbal; do
    "$QT" sim "$sc" --rate 100 -o "$tmp/$sc.csv"
    extra=""
    [ "$sc" = gimbal ] && extra="--gimbal-surface 60"
    # shellcheck disable=SC2086
    (cd "$tmp" && "$QT" plot "$sc.csv" --size 840x600 $extra -o "$out/$sc.png" >/dev/null) # titled by the file's name
    echo "$out/$sc.png"
done
# the notes' part II: a (2,3) torus knot with its minimal-twist frames, as a striped ribbon
awk 'BEGIN { print "t,x,y,z"; for (i = 0; i <= 600; i++) { s = 2 * 3.14159265358979 * i / 600; r = 2 + cos(3 * s);
             printf "%d,%.9f,%.9f,%.9f\n", i, r * cos(2 * s), r * sin(2 * s), -sin(3 * s) } }' > "$tmp/knot.csv"
"$QT" frame "$tmp/knot.csv" --method minimal -o "$tmp/knot-frames.csv" 2>/dev/null
(cd "$tmp" && "$QT" plot knot-frames.csv --tube knot.csv --size 840x600 -o "$out/tube.png" >/dev/null)
echo "$out/tube.png"
