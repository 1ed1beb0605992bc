#!/usr/bin/env bash
# Run the CPU-size reproduction studies of the paper and write the report (docs/REPRODUCTION.md).
#   bash scripts/reproduce.sh [STORE]          # default store: results
#   SIZE=full bash scripts/reproduce.sh STORE  # the paper's sizes (*_full.toml: a GPU or a cluster)
# Runs one study after another (about 57 minutes on a 2-core CPU, 13 of them the atlas); extra arguments for `threebody run`
# (for example --arch cuda or --workers 4) go in RUN_ARGS.
set -euo pipefail
cd "$(dirname "$0")/.."
store=${1:-results}
suffix=""
[ "${SIZE:-cpu}" = full ] && suffix="_full"
tb=${THREEBODY:-threebody}
run() { $tb run "studies/$1$suffix.toml" --store "$store" --quiet ${RUN_ARGS:-} "${@:2}" | tail -1; }
for s in paper_fig2_trajectories paper_msd_example paper_low_energy paper_poincare paper_alpha_energy paper_reflection_strobe \
         paper_alpha_energy_random paper_levy paper_robustness paper_zero_rest_length paper_reflections high_energy; do
  run "$s"
done
run paper_robustness --set integrate.dt=0.005
run paper_robustness --set integrate.integrator=verlet
run paper_robustness --set integrate.integrator=yoshida4
run paper_robustness --precision f32
run paper_unequal_masses
for m in 1.1 1.5 2.0; do run paper_unequal_masses --set "model.masses=[1.0,1.0,$m]"; done
run paper_segment_scan
for d in 1000.0 2500.0 10000.0 25000.0; do run paper_segment_scan --set "observe.msd.segment=$d"; done
run paper_poincare_trapping
run paper_poincare_trapping --set initial.pair_share=0.9
run paper_unequal_masses_lock
run paper_unequal_masses_lock --set "model.masses=[1.0,1.0,1.1]"
for s in paper_levy_bouts paper_alpha_energy_high paper_alpha_energy_high_random angular_momentum; do run "$s"; done
atlas=atlas_cpu
[ "${SIZE:-cpu}" = full ] && atlas=atlas_gpu
$tb run "studies/$atlas.toml" --store "$store" --quiet ${RUN_ARGS:-} | tail -1   # the atlas claims
# the CPU-size claims beside the paper-size ones of the shipped dataset (data/paper-size/README.md);
# PAPER_SIZE=STORE names another store of *_full runs, PAPER_SIZE= none
paper=${PAPER_SIZE-data/paper-size}
[ "${SIZE:-cpu}" = full ] && paper=""
$tb report --store "$store" ${suffix:+--full} ${paper:+--paper-size "$paper"} --out "$store/report$suffix.html" \
   --markdown docs/REPRODUCTION.md
