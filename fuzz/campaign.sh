#!/usr/bin/env bash
# Runs one fuzz target for a while with the campaign's settings (docs/fuzzing.md):
#   RUSTC_BOOTSTRAP=1 cargo fuzz build TARGET     # once (address sanitizer, the default)
#   fuzz/campaign.sh TARGET SECONDS [extra libFuzzer flags...]
# from the repository root. It runs the binary `cargo fuzz build` left in fuzz/target, so a long
# campaign does not rebuild (or stop) when the tree changes under it. The working corpus is fuzz/corpus/TARGET (created, git-ignored),
# read together with the committed seeds and regressions; crashes go to fuzz/artifacts/TARGET/;
# the log, with libFuzzer's final stats, to fuzz/artifacts/TARGET/campaign-DATE.log.
set -euo pipefail
target=${1:?target}
seconds=${2:?seconds}
shift 2
case $target in
  spec_compile) max_len=65536; dict=ivn.dict ;;
  tasks_json | demos_json | model_manifest | pool_manifest) max_len=65536; dict=json.dict ;;
  safetensors) max_len=131072; dict=json.dict ;;
  fd_plan) max_len=4096; dict=plan.dict ;;
  *) echo "unknown target $target" >&2; exit 2 ;;
esac
mkdir -p "fuzz/corpus/$target" "fuzz/artifacts/$target"
dirs=("fuzz/corpus/$target" "fuzz/seeds/$target")
# Fixed regressions join the corpus; an unfixed (`open-*`) one would stop the run at once.
if [ -d "fuzz/regressions/$target" ] && ! ls "fuzz/regressions/$target" | grep -q '^open-'; then
  dirs+=("fuzz/regressions/$target")
fi
log="fuzz/artifacts/$target/campaign-$(date +%Y%m%d-%H%M%S).log"
echo "log: $log"
set +e
bin="fuzz/target/x86_64-unknown-linux-gnu/release/$target"
[ -x "$bin" ] || { echo "build it first: RUSTC_BOOTSTRAP=1 cargo fuzz build $target" >&2; exit 2; }
"$bin" "${dirs[@]}" -artifact_prefix="fuzz/artifacts/$target/" \
  -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 \
  -max_len="$max_len" -dict="fuzz/dicts/$dict" -print_final_stats=1 "$@" >"$log" 2>&1
rc=$?
grep -E "^#[0-9]+.*DONE|ERROR|panicked at|Test unit written|stat::" "$log"
echo "exit $rc"
exit "$rc"
