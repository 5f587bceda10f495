#!/bin/sh
# Redraws every figure committed under docs/figures/ (the README and docs/ show them).
# Run from the repository root after `make demo`: sh docs/make_figures.sh
# About 9 minutes on a 2-core CPU. The npz files go to a temporary directory.
set -e
BIN=.venv/bin
OUT=docs/figures
TMP=$(mktemp -d)
mkdir -p "$OUT"

# The paper's figures and its summary.json (docs/paper.md).
$BIN/jaxpend paper --out "$OUT/paper"
# The period-doubling cascade (docs/explorer.md, README).
$BIN/jaxpend bifurcation --A 1.40:1.48:801 --transient 1500 --samples 128 \
    --out "$TMP/bif.npz" --plot "$OUT/bifurcation.png" --quiet
# Coexisting rotations at A = 1.35 (README, docs/explorer.md).
$BIN/jaxpend basins --theta0 -3.14:3.14:400 --v0 -3:3:400 --A 1.35 \
    --out "$TMP/basins.npz" --plot "$OUT/basins.png" --quiet
$BIN/jaxpend period-map --A 1.0:1.5:100 --omega 0.55:0.8:50 \
    --out "$TMP/period_map.npz" --plot "$OUT/period_map.png" --quiet
# lambda_1 over (A, omega) (docs/lyapunov.md, README).
$BIN/jaxpend lyapunov-map --A 1.0:1.6:64 --omega 0.5:0.9:64 --periods 400 \
    --out "$TMP/lyapunov_map.npz" --plot "$OUT/lyapunov_map.png" --quiet
# The paper's fit window and the converging estimates (docs/lyapunov.md).
$BIN/python benchmarks/lyapunov_fit_window.py
# The other built-in models (README, docs/explorer.md).
$BIN/jaxpend bifurcation --model duffing --gamma 0.2:0.65:1000 --lyapunov \
    --out "$TMP/duffing.npz" --plot "$OUT/duffing_bifurcation.png" --quiet
$BIN/jaxpend period-map --model vanderpol --A 0.02:1.2:80 --omega 0.6:1.4:80 --mu 1 \
    --out "$TMP/vanderpol.npz" --plot "$OUT/vanderpol_entrainment.png" --quiet
$BIN/python docs/kapitza.py "$OUT/kapitza.png"
# Periodic orbits: the cascade's branches over the orbit diagram, and the doubling
# curves A_1(omega), A_2(omega) over the period map (docs/orbits.md, README).
$BIN/jaxpend cascade --A 1.40:1.48 --levels 6 --diagram-points 801 \
    --zoom 1.4755,1.4781,2.2,2.95 --out "$TMP/cascade.npz" --plot "$OUT/orbits_branch.png" > /dev/null
$BIN/jaxpend cascade --A 1.28:1.50 --omega 0.615:0.675:25 --period 1 --diagram-points 111 \
    --out "$TMP/curves.npz" --plot "$OUT/doubling_curves.png" > /dev/null
$BIN/jaxpend continue --model duffing --alpha 1 --beta 1 --delta 0.2 --gamma 1 --omega 1.0:2.6 \
    --max-points 300 --out "$TMP/duffing_branch.npz" --plot "$OUT/duffing_folds.png" > /dev/null
# Attractors found (docs/attractors.md, README): the five Duffing attractors' basins,
# basin fractions over gamma through the double well's tipping point, a fractal
# boundary zoomed (the forced pendulum's Wada basins).
$BIN/jaxpend attractors --model duffing --delta 0.08 --alpha 0 --beta 1 --gamma 0.2 --omega 1 \
    --x0 -1:1:400 --v0 -0.5:1:300 --plot "$OUT/attractors_basins.png" --quiet > /dev/null
$BIN/jaxpend attractors --model duffing --delta 0.15 --alpha -1 --beta 1 --omega 1 \
    --gamma 0.1:0.4:100 --x0 -2.2:2.2 --v0 -2.2:2.2 --samples 10000 --threshold 0.3 \
    --plot "$OUT/attractors_fractions.png" --quiet > /dev/null
$BIN/python docs/attractor_zoom.py "$OUT/attractors_zoom.png" > /dev/null
rm -rf "$TMP"
