#!/usr/bin/env bash
# Runs every fuzzer of fuzz/targets.txt from the build tree BUILD_DIR, each
# from its seed corpus fuzz/corpus/NAME/ and with fuzz/dict/NAME.dict if any.
#   fuzz/run.sh BUILD_DIR time SECONDS   each for SECONDS (make fuzz); new
#                                        inputs are kept in BUILD_DIR/corpus/NAME
#   fuzz/run.sh BUILD_DIR ci             each from the committed corpus only,
#                                        -seed=1 and its fixed -runs (make fuzz-ci),
#                                        so a red run reproduces
# A finding (crash, leak, sanitizer report, timeout, out of memory) is saved
# as BUILD_DIR/findings/NAME-crash-... and fails the run after every fuzzer
# has run. Prints each fuzzer's wall time.
set -uo pipefail
cd "$(dirname "$0")/.."

build_dir=${1:?usage: fuzz/run.sh BUILD_DIR time SECONDS | ci}
mode=${2:?usage: fuzz/run.sh BUILD_DIR time SECONDS | ci}
seconds=${3:-60}
only=${FUZZ_ONLY:-}  # a fuzzer's name: run that one alone

# Every run the same way: one process; a leak, an input slower than 25 s or
# a process over 2 GiB is a finding as much as a crash is. ASan's quarantine
# of freed memory is 16 MiB rather than 256: fuzz_http frees about 1 MiB per
# input (a fresh atlas), and a full 256 MiB quarantine made every input fault
# in new pages (2.7x slower); a use after free within the last few inputs'
# frees is still caught. Reports name file:line with llvm-16's symbolizer.
common=(-rss_limit_mb=2048 -timeout=25 -print_final_stats=1)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:quarantine_size_mb=16}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [[ -z ${ASAN_SYMBOLIZER_PATH:-} && -x /usr/lib/llvm-16/bin/llvm-symbolizer ]]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-16/bin/llvm-symbolizer
fi

mkdir -p "$build_dir/findings"
failed=()
while read -r name runs _; do
  [[ $name == fuzz_* ]] || continue
  [[ -z $only || $only == "$name" ]] || continue
  corpus=fuzz/corpus/$name
  # A dictionary of the format's keywords, when it has one.
  dict=()
  [[ -f fuzz/dict/$name.dict ]] && dict=(-dict="fuzz/dict/$name.dict")
  start=$SECONDS
  if [[ $mode == ci ]]; then
    # New inputs go to a scratch folder so the committed corpus stays as it is.
    # -use_cmp=0: libFuzzer's comparison tracing feeds heap addresses (pointer
    # comparisons in inlined std code) into its mutations, so two runs with
    # the same seed part ways; without it every parser fuzzer's run is the
    # same run everywhere (fuzz_http's nearly: the atlas reads the clock).
    scratch=$(mktemp -d)
    "$build_dir/fuzz/$name" "${common[@]}" "${dict[@]}" -use_cmp=0 -seed=1 -runs="$runs" \
      -artifact_prefix="$build_dir/findings/$name-" "$scratch" "$corpus" \
      >"$build_dir/findings/$name.log" 2>&1
    rc=$?
    rm -rf "$scratch"
  else
    mkdir -p "$build_dir/corpus/$name"
    "$build_dir/fuzz/$name" "${common[@]}" "${dict[@]}" -max_total_time="$seconds" \
      -artifact_prefix="$build_dir/findings/$name-" "$build_dir/corpus/$name" "$corpus" \
      >"$build_dir/findings/$name.log" 2>&1
    rc=$?
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$build_dir/findings/$name.log" | grep -o '[0-9]*$')
  if [[ $rc == 0 ]]; then
    echo "fuzz: $name ok, ${execs:-?} runs in $((SECONDS - start)) s"
  else
    echo "fuzz: $name FOUND A PROBLEM after $((SECONDS - start)) s (exit $rc); log: $build_dir/findings/$name.log"
    grep -m 3 -E 'ERROR|runtime error|fuzz check failed|Test unit written' "$build_dir/findings/$name.log" | sed 's/^/  /'
    failed+=("$name")
  fi
done <fuzz/targets.txt

if ((${#failed[@]})); then
  echo "fuzz: findings in ${failed[*]}; reproduce one with $build_dir/fuzz/NAME $build_dir/findings/NAME-crash-..."
  exit 1
fi
