#!/usr/bin/env bash
# Regenerates every bundled flight in this folder, bit for bit (fixed seeds, deterministic
# simulator and writer). Run from anywhere: `bash flights/generate.sh`.
# Each line below is also what the end-to-end test `bundled_flights_regenerate_bit_for_bit`
# replays, so keep one `simulate` invocation per line.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin aerofit
sim() { ./target/release/aerofit simulate "$@"; }

# Ultra Stick 120: identification flights (doublets and 3-2-1-1s, rpm steps) at four trims.
sim --aircraft ultrastick120 --maneuver doublets --airspeed-mps 13 --duration-s 150 --seed 1013 -o flights/us120_v13_id.parquet
sim --aircraft ultrastick120 --maneuver doublets --airspeed-mps 16 --duration-s 150 --seed 1016 -o flights/us120_v16_id.parquet
sim --aircraft ultrastick120 --maneuver doublets --airspeed-mps 19 --duration-s 150 --seed 1019 -o flights/us120_v19_id.parquet
sim --aircraft ultrastick120 --maneuver doublets --airspeed-mps 22 --duration-s 150 --seed 1022 -o flights/us120_v22_id.parquet
# Holdouts at 19 m/s with other input shapes: still air, and 5 m/s wind with light turbulence.
sim --aircraft ultrastick120 --maneuver doublets --input-set holdout --airspeed-mps 19 --duration-s 150 --seed 2019 -o flights/us120_v19_holdout.parquet
sim --aircraft ultrastick120 --maneuver mixed --input-set holdout --airspeed-mps 19 --duration-s 150 --seed 2119 --wind-ned 5,0,0 --turbulence light -o flights/us120_v19_mixed_wind5_turb.parquet
# Sustained 45 and 30 deg banked turns (thesis Flight 18).
sim --aircraft ultrastick120 --maneuver turns --airspeed-mps 19 --duration-s 120 --seed 3019 -o flights/us120_v19_turns.parquet
# Speed sweep from 21 m/s down to 13 m/s and back, with 45 deg turns (thesis Flight 26); it
# ends back at 21 m/s, before the plan's closing turn.
sim --aircraft ultrastick120 --maneuver speed-sweep --airspeed-mps 21 --duration-s 190 --seed 4021 -o flights/us120_sweep_21_13.parquet
# Cessna 172: identification and holdout flights at two trims.
sim --aircraft c172 --maneuver doublets --airspeed-mps 45 --duration-s 240 --seed 5045 -o flights/c172_v45_id.parquet
sim --aircraft c172 --maneuver doublets --airspeed-mps 60 --duration-s 240 --seed 5060 -o flights/c172_v60_id.parquet
# Cessna 172: two more trims between, for a scheduled set.
sim --aircraft c172 --maneuver doublets --airspeed-mps 50 --duration-s 240 --seed 5050 -o flights/c172_v50_id.parquet
sim --aircraft c172 --maneuver doublets --airspeed-mps 55 --duration-s 240 --seed 5055 -o flights/c172_v55_id.parquet
# Cessna 172 speed sweep from 60 m/s down to 45 m/s and back, with 45 deg turns.
sim --aircraft c172 --maneuver speed-sweep --airspeed-mps 60 --sweep-min-mps 45 --duration-s 300 --seed 4060 -o flights/c172_sweep_60_45.parquet
sim --aircraft c172 --maneuver doublets --input-set holdout --airspeed-mps 45 --duration-s 200 --seed 6045 -o flights/c172_v45_holdout.parquet
sim --aircraft c172 --maneuver doublets --input-set holdout --airspeed-mps 60 --duration-s 200 --seed 6060 -o flights/c172_v60_holdout.parquet
