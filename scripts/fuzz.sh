#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang) and runs each for SECONDS (default 60).
# Fails on the first finding; the crashing input is left in build-fuzz/.
# Targets: all ten, or the ones named after SECONDS (scripts/fuzz.sh 1200 fuzz_take).
# Seeds: the committed minimised corpora fuzz/corpus/<target>/ plus test files; see
# docs/FUZZING.md (also for a long campaign and minimising a corpus).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  targets=(fuzz_mmh fuzz_natnet fuzz_xsens fuzz_vmc fuzz_bvh fuzz_k4abt_json fuzz_config fuzz_api fuzz_take fuzz_legacy_mmh)
fi
cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]}"

# Copies the small test files matching the globs into a corpus (big ones would raise
# libFuzzer's input length and slow every run).
seed_small() {
  local corpus=$1
  shift
  for f in "$@"; do
    [[ -f $f && $(stat -c %s "$f") -le 16384 ]] && cp "$f" "$corpus/"
  done
  return 0
}

for target in "${targets[@]}"; do
  corpus="build-fuzz/corpus/$target"
  mkdir -p "$corpus"
  extra=()
  if [[ -d fuzz/corpus/$target ]]; then cp fuzz/corpus/"$target"/* "$corpus/" 2>/dev/null || true; fi
  case $target in
    fuzz_natnet)
      # The real captures, prefixed with a version selector byte.
      i=0
      for f in tests/data/natnet/*/*.bin tests/data/natnet/*.bin; do
        [[ -f $f ]] || continue
        for v in 4 5 6; do { printf "\\x0$v"; cat "$f"; } > "$corpus/seed_${i}_$v"; done
        i=$((i + 1))
      done
      ;;
    fuzz_bvh)
      seed_small "$corpus" tests/data/bvh/*.bvh
      extra=(-max_len=16384)
      ;;
    fuzz_k4abt_json)
      seed_small "$corpus" tests/data/azure_kinect/*.json tests/data/azure_kinect/bad/*.json
      extra=(-max_len=16384)
      ;;
    fuzz_config | fuzz_api | fuzz_legacy_mmh)
      extra=(-max_len=16384)
      ;;
    fuzz_take)
      # Whole take files (the seed is 10 KB with 512-byte pages) as well as row recipes.
      extra=(-max_len=32768)
      ;;
  esac
  echo "fuzz: $target for ${seconds}s"
  (cd build-fuzz && "./$target" -max_total_time="$seconds" -timeout=10 -print_final_stats=1 "${extra[@]}" "corpus/$target" 2>&1 | tail -4)
done
echo "fuzz: no findings"
