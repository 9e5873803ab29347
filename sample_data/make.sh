#!/bin/sh
# Regenerate the sample sessions byte-identically (fixed seeds, no dates in simulated files).
# Usage: sh sample_data/make.sh [OUTPUT_FOLDER]   (default: the folder of this script)
# Set ISOCORRECT to the command to run (default: isocorrect).
set -eu
HERE=$(cd "$(dirname "$0")" && pwd)
OUT=${1:-$HERE}
IC=${ISOCORRECT:-isocorrect}
KNEE="--effects offset,gravity --set E=0.075 --set phi_deg=100 --set arm_length_m=0.4 --set limb_mass_kg=4.5 --set limb_com_m=0.2"
mkdir -p "$OUT/clinic/Patient 01" "$OUT/clinic/Patient 02" "$OUT/clinic/Patient 03"

# A knee isokinetic session: offset 3 cm on a 40 cm arm (E = 7.5 %) at phi = 100 deg,
# perfect gravity weighing by the ergometer, 60 deg/s, physiological torque-angle profile,
# 0.5 N.m sensor noise low-passed at 20 Hz.
$IC --quiet simulate --out "$OUT/knee_60dps.csv" $KNEE --speed-dps 60 --torque-nm 150 \
    --profile physiological --contraction concentric --reps 3 --noise-nm 0.5 --lowpass-hz 20 --seed 1

# A small clinic folder for the batch demo (names with spaces).
$IC --quiet simulate --out "$OUT/clinic/Patient 01/knee 60dps left.csv" $KNEE --speed-dps 60 \
    --torque-nm 140 --profile physiological --contraction concentric --reps 3 --noise-nm 0.5 --lowpass-hz 20 --seed 11
$IC --quiet simulate --out "$OUT/clinic/Patient 01/knee 180dps left.csv" $KNEE --speed-dps 180 \
    --torque-nm 100 --profile physiological --contraction concentric --reps 5 --noise-nm 0.5 --lowpass-hz 20 --seed 12
$IC --quiet simulate --out "$OUT/clinic/Patient 02/knee 60dps right.csv" $KNEE --speed-dps 60 \
    --torque-nm 180 --profile physiological --contraction concentric --reps 3 --noise-nm 0.5 --lowpass-hz 20 --seed 21
$IC --quiet simulate --out "$OUT/clinic/Patient 02/knee isometric right.csv" $KNEE --protocol isometric \
    --range-deg -80 -10 --n-angles 4 --torque-nm 150 --reps 1 --noise-nm 0.5 --lowpass-hz 20 --seed 22
$IC --quiet simulate --out "$OUT/clinic/Patient 03/knee con-ecc 30dps.csv" $KNEE --speed-dps 30 \
    --torque-nm 120 --profile physiological --contraction con-ecc --reps 2 --noise-nm 0.5 --lowpass-hz 20 --seed 31
