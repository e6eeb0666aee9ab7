#!/usr/bin/env bash
# Imports the JSBSim flights handed over as CSV (NAME.csv, NAME.meta.json, README.md and the
# OpenFlightSim licence in DIR) into this folder as Parquet with their sidecars unchanged.
# Usage: bash flights/jsbsim/import.sh DIR   (run from anywhere)
set -euo pipefail
src="${1:?usage: import.sh DIR (the folder holding the JSBSim CSV flights)}"
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here/../.."
cargo build --release --quiet --bin aerofit
for csv in "$src"/*.csv; do
    name="$(basename "$csv" .csv)"
    ./target/release/aerofit convert "$csv" -o "$here/$name.parquet"
    # The sidecar exactly as handed over (convert writes its own reading of it).
    cp "$src/$name.meta.json" "$here/$name.meta.json"
    chmod 644 "$here/$name.meta.json"
done
cp "$src/LICENSE_OpenFlightSim.md" "$here/" && chmod 644 "$here/LICENSE_OpenFlightSim.md"
echo "imported $(ls "$src"/*.csv | wc -l) flights; update README.md by hand from $src/README.md"
