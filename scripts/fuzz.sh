#!/usr/bin/env bash
# Runs every fuzz target of crates/gearscope/tests/fuzz.rs for a fixed time
# and prints, per target, the executions run and the crashes found.
#
#   scripts/fuzz.sh                       # 60 s per target, seed 27
#   FUZZ_SECONDS=600 FUZZ_SEED=$RANDOM scripts/fuzz.sh
#   scripts/fuzz.sh npy wav               # only the targets whose test name contains these
#
# The targets run one after the other (one test thread), so the time is
# about FUZZ_SECONDS times the number of targets. A crash (a panic, an
# execution slower than 2 s, or an error message that is not one sentence)
# is shrunk, printed with its input and saved under
# $CARGO_TARGET_DIR/tmp/fuzz-crashes/TARGET/; an input that aborts the
# process (an allocation failure) is left there as last-input.bin. Make each
# a `regression_*` test in fuzz.rs and fix it. The normal test command runs
# the same targets for 0.3 s each.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
seconds="${FUZZ_SECONDS:-60}"
seed="${FUZZ_SEED:-27}"
filter=("$@")
[ ${#filter[@]} -eq 0 ] && filter=("fuzz_")
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
echo "fuzzing for ${seconds} s per target, seed ${seed}"
status=0
for f in "${filter[@]}"; do
  GEARSCOPE_FUZZ_SECONDS="$seconds" GEARSCOPE_FUZZ_SEED="$seed" GEARSCOPE_FUZZ_KEEP_INPUT=1 \
    cargo test --release -q -p gearscope --test fuzz -- --test-threads 1 --nocapture "$f" \
    >"$log" 2>&1 || status=1
  # the report lines (a line may start with the test harness's "test X ... ")
  grep -oE 'fuzz [a-z0-9-]+: [0-9]+ executions, [0-9]+ crashes in [0-9.]+ s.*' "$log" || true
  grep -E '^  |crashed [0-9]+ times' "$log" || true
  grep -E '^test result' "$log" || { tail -20 "$log"; status=1; }
done
# an input that aborted the process (it could not be reported) is kept
target_dir="${CARGO_TARGET_DIR:-$root/target}"
for f in "$target_dir"/tmp/fuzz-crashes/*/last-input.bin; do
  [ -e "$f" ] && { echo "the process aborted on the input kept in $f"; status=1; }
done
exit $status
