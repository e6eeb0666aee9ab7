#!/usr/bin/env bash
# Simulates the tuning flights the air data filter's defaults were chosen on (see
# crates/airdata/src/tuning.rs): seeds, winds and speeds that no bundled flight uses, so the
# flights the tests judge stay out of the choice. Usage: flights.sh DIR
set -euo pipefail
dir=${1:?usage: flights.sh DIR}
cd "$(dirname "$0")/../../.."
cargo build --release --quiet --bin aerofit
mkdir -p "$dir"
sim() { ./target/release/aerofit simulate "$@" >/dev/null; }
u=(--aircraft ultrastick120 --airspeed-mps 19)
c=(--aircraft c172)
sim "${u[@]}" --maneuver doublets --input-set holdout --duration-s 150 --seed 21 -o "$dir/u_hold_21.parquet"
sim "${u[@]}" --maneuver doublets --input-set holdout --duration-s 150 --seed 22 --wind-ned 0,4,0 -o "$dir/u_hold_22w.parquet"
sim "${u[@]}" --maneuver turns --duration-s 120 --seed 23 -o "$dir/u_turns_23.parquet"
sim "${u[@]}" --maneuver turns --duration-s 120 --seed 24 --wind-ned -3,3,0 -o "$dir/u_turns_24w.parquet"
sim "${u[@]}" --maneuver mixed --input-set holdout --duration-s 150 --seed 25 --wind-ned 0,-4,0 -o "$dir/u_mixed_25w.parquet"
sim "${u[@]}" --maneuver mixed --input-set holdout --duration-s 150 --seed 26 --wind-ned -4,2,0 --turbulence light -o "$dir/u_turb_26.parquet"
sim "${u[@]}" --maneuver mixed --input-set holdout --duration-s 150 --seed 27 --wind-ned 3,-3,0 --turbulence light -o "$dir/u_turb_27.parquet"
sim "${u[@]}" --maneuver mixed --input-set holdout --duration-s 150 --seed 35 --wind-ned 0,5,0 --turbulence light -o "$dir/u_turb_35.parquet"
sim "${u[@]}" --maneuver mixed --input-set holdout --duration-s 150 --seed 36 --wind-ned -5,0,0 --turbulence light -o "$dir/u_turb_36.parquet"
sim "${u[@]}" --maneuver turns --duration-s 120 --seed 37 --wind-ned 2,3,0 --turbulence light -o "$dir/u_turb_37.parquet"
sim "${u[@]}" --maneuver doublets --input-set holdout --duration-s 150 --seed 38 --wind-ned 4,0,0 --turbulence light -o "$dir/u_turb_38.parquet"
sim --aircraft ultrastick120 --maneuver speed-sweep --airspeed-mps 21 --duration-s 190 --seed 28 --wind-ned 2,2,0 -o "$dir/u_sweep_28.parquet"
sim --aircraft ultrastick120 --maneuver doublets --input-set holdout --airspeed-mps 16 --duration-s 150 --seed 33 -o "$dir/u_hold16_33.parquet"
sim "${c[@]}" --maneuver doublets --input-set holdout --airspeed-mps 50 --duration-s 200 --seed 29 -o "$dir/c_hold50_29.parquet"
sim "${c[@]}" --maneuver doublets --input-set holdout --airspeed-mps 55 --duration-s 200 --seed 30 --wind-ned 5,0,0 -o "$dir/c_hold55_30.parquet"
sim "${c[@]}" --maneuver speed-sweep --airspeed-mps 60 --sweep-min-mps 45 --duration-s 300 --seed 31 -o "$dir/c_sweep_31.parquet"
sim "${c[@]}" --maneuver mixed --input-set holdout --airspeed-mps 50 --duration-s 200 --seed 32 --wind-ned 0,5,0 -o "$dir/c_mixed50_32.parquet"
sim "${c[@]}" --maneuver turns --airspeed-mps 45 --duration-s 150 --seed 34 --wind-ned 3,3,0 -o "$dir/c_turns45_34.parquet"
echo "wrote 18 tuning flights to $dir"
