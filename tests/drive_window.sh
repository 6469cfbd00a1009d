#!/usr/bin/env bash
# Drive the real window as a person would: Xvfb, xdotool clicks and drags, ImageMagick screenshots.
#   bash tests/drive_window.sh [OUT_DIR]     (default: assets/screenshots)
# Opens the demo shape, clicks a vertex, shift-clicks two more, drags to rotate, switches views with
# the keyboard-free combo box, and saves a screenshot after each step.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-assets/screenshots}"
mkdir -p "$out"
export HKS_VIEWER_CACHE="${HKS_VIEWER_CACHE:-$(mktemp -d)}"
Xvfb :93 -screen 0 1600x1000x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
trap 'kill $app $xvfb 2>/dev/null || true' EXIT
export DISPLAY=:93 QT_QPA_PLATFORM=xcb
sleep 1
.venv/bin/hks-viewer --k 100 >/dev/null 2>&1 &
app=$!
for _ in $(seq 60); do
  win=$(xdotool search --onlyvisible --name "hks-viewer" 2>/dev/null | head -n1 || true)
  [ -n "$win" ] && break
  sleep 0.5
done
[ -n "$win" ] || { echo "window did not appear"; exit 1; }
xdotool windowmove "$win" 0 0 windowsize "$win" 1600 1000
sleep 6   # the spectrum of the demo shape (cache: instant the second time)
shot() { /usr/bin/convert x:root -crop 1600x1000+0+0 "$out/$1.png" 2>/dev/null || import -window root "$out/$1.png"; echo "$out/$1.png"; }
shot 01-opened
# click a vertex on a protrusion (left part of the 3-D view), then pin two more with shift
xdotool mousemove 520 470 click 1; sleep 1
xdotool keydown shift mousemove 790 245 click 1 mousemove 700 480 click 1 keyup shift; sleep 1
shot 02-three-pins
# drag to rotate: press, move, release
xdotool mousemove 500 450 mousedown 1 mousemove 560 450 mousemove 620 470 mouseup 1; sleep 1
shot 03-rotated
# switch the view to the similarity map, then the matches (the combo box at the top right)

xdotool mousemove 1380 95 click 1; sleep 0.5; xdotool key Down Return; sleep 1
shot 04-similarity
xdotool mousemove 1380 95 click 1; sleep 0.5; xdotool key Down Return; sleep 1
shot 05-matches
