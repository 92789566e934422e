#!/usr/bin/env bash
# Crash drills for training: kill -9 at random moments, a file-size limit, damaged checkpoints and
# two jobs on one folder, on a tiny model. What must hold (docs/reliability.md):
#   - after every kill the last checkpoint loads (`interact2ar checkpoint`), the log ends in a
#     complete line and every line parses, and --resume carries on;
#   - the finished, killed-and-resumed run logs steps 1..N once each, with the same losses as an
#     uninterrupted run (resume is exact);
#   - a checkpoint write past a file-size limit fails with one clear line and keeps the previous
#     checkpoint; a truncated or overwritten checkpoint is refused naming the file;
#   - a second job on a folder another job holds is refused, and the first is unharmed.
#
# Usage: bash scripts/crash_drill.sh [trials (default 20)] [build dir (default build)]
# Prints one line per drill and a summary; exits non-zero at the first failure.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
trials="${1:-20}"
build="${2:-$repo/build}"
exe="$build/bin/interact2ar"
[ -x "$exe" ] || { echo "crash_drill: $exe not found (run scripts/setup.sh)" >&2; exit 2; }
work="$(mktemp -d "${TMPDIR:-/tmp}/interact2ar-drill.XXXXXX")"
trap 'kill -9 $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
export INTERACT2AR_PROGRESS=plain OMP_WAIT_POLICY=PASSIVE
fail() { echo "crash_drill: FAIL: $*" >&2; exit 1; }
# Every trial kills the same run further on: 400 steps a trial (at least 1,200) leave room for all.
steps=$(( trials * 400 > 1200 ? trials * 400 : 1200 ))

# A 12-sequence dataset, two-word vectors and the smallest model: quick steps to kill between.
"$exe" --log-level warn data synth --out "$work/data" --preset custom --sequences 12 --seed 3 >/dev/null
printf '%s' '{"dimensions":2,"words":["two","people"],"vectors":{"two":[0.5,1,1.1,0],"people":[2,3,3.6,1]}}' >"$work/wink.json"
"$exe" --log-level warn text build-cache --json "$work/wink.json" --out "$work/glove.bin" >/dev/null
cat >"$work/tiny.json" <<JSON
{"name": "drill", "seed": 5, "job": "train",
 "data": {"root": "$work/data", "cache_dir": "$work/cache", "min_frames": 8},
 "model": {"text_encoder": {"type": "text_encoder.glove_transformer", "cache": "$work/glove.bin", "width": 8, "heads": 1,
                            "ff": 8, "layers": 1, "pooled_dims": 4},
           "denoiser": {"type": "denoiser.intergen", "condition_dims": 4, "blocks": 1, "heads": 1, "latent": 8, "ff": 8}},
 "training": {"steps": $steps, "batch_size": 2, "crop_frames": 8, "log_every": 5, "checkpoint_every": 25, "threads": 1}}
JSON
train() { "$exe" --log-level warn --threads 1 train "$work/tiny.json" --output-dir "$1" "${@:2}"; }
# In the background as the process itself (not a subshell around it), so $! is what gets killed.
train_in_background() { (exec "$exe" --log-level warn --threads 1 train "$work/tiny.json" --output-dir "$1" "${@:2}") & }

# The log's steps and losses as "step total" lines; fails on a line that does not parse.
log_steps() {
  /usr/bin/python3 - "$1" <<'PY'
import json, sys
text = open(sys.argv[1], encoding="utf-8").read()
if text and not text.endswith("\n"):
    sys.exit("torn last line: %r" % text.rsplit("\n", 1)[-1][:80])
for n, line in enumerate(text.splitlines(), 1):
    try:
        j = json.loads(line)
    except ValueError:
        sys.exit("line %d does not parse: %r" % (n, line[:80]))
    if "step" in j:
        print(j["step"], repr(j["total"]))
PY
}
checkpoint_step() { "$exe" --log-level warn checkpoint "$1" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["step"])'; }

echo "[drill] reference: an uninterrupted run of $steps steps" >&2
train "$work/reference" >/dev/null
log_steps "$work/reference/train_log.jsonl" >"$work/reference.steps"

echo "[drill] $trials kills at random moments" >&2
run="$work/killed"
kills=0 loads=0
for trial in $(seq 1 "$trials"); do
  resume=()
  [ -f "$run/checkpoint.pt" ] && resume=(--resume)
  train_in_background "$run" "${resume[@]}" >/dev/null 2>"$work/stderr"
  pid=$!
  sleep "$(/usr/bin/python3 -c "import random; print(round(random.uniform(0.5, 4.0), 2))")"
  if kill -9 "$pid" 2>/dev/null; then kills=$((kills + 1)); fi
  wait "$pid" 2>/dev/null || true
  grep -q "another interact2ar job" "$work/stderr" && fail "trial $trial: the killed job still held the folder"
  if [ -f "$run/checkpoint.pt" ]; then
    step="$(checkpoint_step "$run/checkpoint.pt")" || fail "trial $trial: the checkpoint does not load"
    loads=$((loads + 1))
  else
    step=none
  fi
  [ -f "$run/train_log.jsonl" ] && { log_steps "$run/train_log.jsonl" >/dev/null || fail "trial $trial: the log is damaged"; }
  echo "[drill] trial $trial: killed, checkpoint at step $step, log whole" >&2
  [ "$step" = "$steps" ] && break
done
train "$run" $([ -f "$run/checkpoint.pt" ] && echo --resume) >/dev/null
[ "$(checkpoint_step "$run/checkpoint.pt")" = "$steps" ] || fail "the resumed run did not reach step $steps"
log_steps "$run/train_log.jsonl" >"$work/killed.steps"
cmp -s "$work/reference.steps" "$work/killed.steps" \
  || fail "the killed-and-resumed run's log differs from the uninterrupted run's: $(diff "$work/reference.steps" "$work/killed.steps" | head -3 | tr '\n' ' ')"
echo "[drill] $kills kill(s), $loads checkpoint load(s); the resumed run logs every 5th step from 5 to $steps once, losses equal to the uninterrupted run's" >&2
[ -n "$(find "$run" -name '*.tmp.*')" ] && fail "temporary files left in $run"

echo "[drill] a file-size limit below the checkpoint's size" >&2
# The long run's log may be larger than that limit: set it aside, so the checkpoint meets it first.
mv "$run/train_log.jsonl" "$work/killed_log.jsonl"
size_kb=$(( $(stat -c %s "$run/checkpoint.pt") / 1024 / 2 ))
if (ulimit -f "$size_kb"; train "$run" --resume --set training.steps=$((steps + 4)) >/dev/null 2>"$work/stderr"); then
  fail "training past a file-size limit succeeded"
fi
grep -q "checkpoint" "$work/stderr" || fail "no clear error past the file-size limit: $(tail -1 "$work/stderr")"
[ "$(wc -l <"$work/stderr")" -le 2 ] || fail "the error is not one line: $(cat "$work/stderr")"
[ "$(checkpoint_step "$run/checkpoint.pt")" = "$steps" ] || fail "the previous checkpoint was not kept"
echo "[drill] refused: $(tail -1 "$work/stderr")" >&2

echo "[drill] damaged checkpoints" >&2
cp "$run/checkpoint.pt" "$work/whole.pt"
head -c $(( $(stat -c %s "$work/whole.pt") / 2 )) "$work/whole.pt" >"$work/truncated.pt"
cp "$work/whole.pt" "$work/overwritten.pt"
printf 'garbage%.0s' $(seq 1 200) | dd of="$work/overwritten.pt" bs=1 seek=2000 conv=notrunc status=none
: >"$work/empty.pt"
for damaged in truncated overwritten empty; do
  if "$exe" checkpoint "$work/$damaged.pt" >/dev/null 2>"$work/stderr"; then fail "the $damaged checkpoint loaded"; fi
  grep -q "$damaged.pt" "$work/stderr" || fail "the error for the $damaged checkpoint does not name the file: $(cat "$work/stderr")"
  echo "[drill] $damaged: $(tail -1 "$work/stderr" | cut -c1-160)" >&2
done
cp "$work/truncated.pt" "$run/checkpoint.pt"
if train "$run" --resume >/dev/null 2>"$work/stderr"; then fail "--resume from a truncated checkpoint succeeded"; fi
grep -q "checkpoint.pt" "$work/stderr" || fail "--resume from a truncated checkpoint: $(cat "$work/stderr")"

echo "[drill] two jobs on one folder" >&2
train_in_background "$work/shared" --set training.steps=100000 >/dev/null 2>&1
first=$!
for _ in $(seq 1 100); do [ -f "$work/shared/.lock" ] && [ -s "$work/shared/.lock" ] && break; sleep 0.1; done
if train "$work/shared" >/dev/null 2>"$work/stderr"; then fail "a second job on a held folder ran"; fi
grep -q "another interact2ar job (pid $first)" "$work/stderr" || fail "the second job's error: $(cat "$work/stderr")"
kill -0 "$first" 2>/dev/null || fail "the first job died"
kill -INT "$first"; wait "$first" || true
echo "[drill] refused: $(tail -1 "$work/stderr" | cut -c1-160)" >&2
echo "[drill] all drills passed ($kills kills)" >&2
