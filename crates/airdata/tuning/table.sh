#!/usr/bin/env bash
# Runs `aerofit estimate` on the tuning flights (made by flights.sh) and prints, per flight,
# RMS V [m/s], alpha, beta [deg], the % of samples inside 3 sigma of each and the rejected
# updates, then the summaries tuning.rs quotes: the 14 flights of the default tuning (two of
# them in light turbulence, with its preset), and the six light-turbulence flights alone.
# Usage: table.sh DIR [TUNING.json [TURBULENCE_TUNING.json]] (the second file is laid over
# the light-turbulence preset for the turbulent flights). Needs jq.
set -euo pipefail
dir=${1:?usage: table.sh DIR [TUNING.json [TURBULENCE_TUNING.json]]}
calm=(); [ -n "${2:-}" ] && calm=(--tuning "$2")
rough=(); [ -n "${3:-}" ] && rough=(--tuning "$3")
cd "$(dirname "$0")/../../.."
cargo build --release --quiet --bin aerofit
one() {
  local model=$1 flight=$2; shift 2
  ./target/release/aerofit estimate --model "models/$model" "$dir/$flight.parquet" \
    -o "$dir/$flight.estimate.csv" --json "$@" 2>/dev/null |
    jq -r --arg n "$flight" '[$n, (.airspeed_mps.rms*100|round/100),
      (.alpha_rad.rms*5729.58|round/100), (.beta_rad.rms*5729.58|round/100),
      (.airspeed_mps.inside_3sigma*1000|round/10), (.alpha_rad.inside_3sigma*1000|round/10),
      (.beta_rad.inside_3sigma*1000|round/10), .rejected_updates] | @tsv'
}
{
  for f in u_hold_21 u_hold_22w u_turns_23 u_turns_24w u_mixed_25w; do
    one ultrastick120_v19.json $f ${calm[@]+"${calm[@]}"}
  done
  for f in u_turb_26 u_turb_27; do
    one ultrastick120_v19.json $f --turbulence light ${rough[@]+"${rough[@]}"}
  done
  for f in u_sweep_28 u_hold16_33; do
    one ultrastick120_set.json $f ${calm[@]+"${calm[@]}"}
  done
  for f in c_hold50_29 c_hold55_30 c_sweep_31 c_mixed50_32 c_turns45_34; do
    one c172_set.json $f ${calm[@]+"${calm[@]}"}
  done
} >"$dir/table.tsv"
for f in u_turb_35 u_turb_36 u_turb_37 u_turb_38; do
  one ultrastick120_v19.json $f --turbulence light ${rough[@]+"${rough[@]}"}
done >"$dir/turbulence.tsv"
grep '^u_turb' "$dir/table.tsv" >>"$dir/turbulence.tsv"
(echo -e "flight\tV\talpha\tbeta\tin_V\tin_alpha\tin_beta\trejected"; cat "$dir/table.tsv"
  grep -v -e u_turb_26 -e u_turb_27 "$dir/turbulence.tsv") | column -t
summary='{n++; v+=$2; a+=$3; b+=$4; for (i = 5; i <= 7; i++) { if ($i < 99) low++; if (n == 1 && i == 5 || $i < worst) worst = $i } }
  END { printf "mean RMS V %.3f m/s, alpha %.3f deg, beta %.3f deg; %d of %d entries below 99%% inside 3 sigma, worst %.1f%%\n", v/n, a/n, b/n, low, 3*n, worst }'
echo -n "14 flights: "; awk "$summary" "$dir/table.tsv"
echo -n "6 light-turbulence flights: "; awk "$summary" "$dir/turbulence.tsv"
