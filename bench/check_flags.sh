#!/usr/bin/env bash
# The command lines of the bench programs (CLI11), without running a benchmark:
# for every program given,
#   - `--help` exits 0 and lists --json;
#   - `--no-such-flag` exits non-zero, naming the flag on stderr;
#   - malformed values are errors too: `--json` without its FILE, and a word
#     for the first numeric option that --help lists (e.g. `--seed UINT`);
#   - none of these runs starts work: each exits within its 10 s timeout (a
#     benchmark takes minutes) and leaves nothing in its empty working
#     directory (no database cache, no JSON).
# The runs work in a temporary directory (removed at the end), with --db-cache
# pointed into it where the program has that flag. No network.
# Usage: check_flags.sh BENCH_PROGRAM...
set -u
shopt -s nullglob dotglob
if [ $# -eq 0 ]; then
  echo "usage: $0 BENCH_PROGRAM..." >&2
  exit 2
fi
tmp="$(mktemp -d "${TMPDIR:-/tmp}/bench_flags.XXXXXX")" || exit 1
trap 'rm -rf "$tmp"' EXIT

# check NAME DETAIL COMMAND...: "ok NAME" when COMMAND succeeds, else "FAIL NAME: DETAIL".
check() {
  local name="$1" detail="$2"
  shift 2
  if "$@"; then echo "ok   $name"; else echo "FAIL $name: $detail"; fi
}
contains() { [[ "$1" == *"$2"* ]]; }
# The run exited with an error of its own (not 0, nor 124: timeout's, it started work).
failed_fast() { [ "$rc" -ne 0 ] && [ "$rc" -ne 124 ]; }
# The run wrote nothing: neither in its working directory nor a --db-cache.
no_work() { [ -z "$left" ] && [ ! -e "$tmp/$name.cache" ]; }

# run PROGRAM ARGS...: runs it in a new empty directory; sets rc, out, err and
# left (the files it left there).
runs=0
run() {
  runs=$((runs + 1))
  local dir="$tmp/$name.$runs"
  mkdir "$dir" || { echo "FAIL $name: cannot create $dir"; exit 1; }
  (cd "$dir" && exec timeout 10 "$@" >"$dir.out" 2>"$dir.err")
  rc=$?
  out="$(<"$dir.out")"
  err="$(<"$dir.err")"
  local files=("$dir"/*)
  left="${files[*]##*/}"
}

check_program() {  # PROGRAM; its report goes to stdout
  local program="$1" help numeric
  local -a cache=()
  name="${program##*/}"
  if [ ! -x "$program" ]; then
    check "$name is an executable" "$program" false
    return
  fi

  run "$program" --help
  help="$out"
  check "$name --help exits 0" "exit $rc; stderr: ${err:0:300}" [ "$rc" -eq 0 ]
  check "$name --help lists --json" "stdout: ${out:0:300}" contains "$help" --json
  check "$name --help starts no work" "left: $left" no_work
  if contains "$help" --db-cache; then cache=(--db-cache "$tmp/$name.cache"); fi

  run "$program" "${cache[@]}" --no-such-flag --json out.json
  check "$name --no-such-flag exits non-zero" "exit $rc; stderr: ${err:0:300}" failed_fast
  check "$name --no-such-flag is named on stderr" "stderr: ${err:0:300}" contains "$err" no-such-flag
  check "$name --no-such-flag starts no work" "left: $left" no_work

  run "$program" "${cache[@]}" --json
  check "$name --json without FILE is an error" "exit $rc; stderr: ${err:0:300}" failed_fast
  check "$name --json without FILE starts no work" "left: $left" no_work

  # The first numeric option in the help ("  --seed UINT=1  ..."), given a word.
  if [[ "$help" =~ (--[a-z][a-z-]*)\ (INT|UINT|FLOAT) ]]; then
    numeric="${BASH_REMATCH[1]}"
    run "$program" "${cache[@]}" "$numeric" not-a-number
    check "$name $numeric not-a-number is an error" "exit $rc; stderr: ${err:0:300}" failed_fast
    check "$name $numeric not-a-number is named on stderr" "stderr: ${err:0:300}" contains "$err" "$numeric"
    check "$name $numeric not-a-number starts no work" "left: $left" no_work
  fi
}

# The programs are checked in parallel (a run costs ~0.1-0.2 s, mostly the
# dynamic loading of PCL and friends); the report comes in the order given.
i=0
for program in "$@"; do
  check_program "$program" >"$tmp/report.$i" 2>&1 &
  i=$((i + 1))
done
wait
for ((k = 0; k < i; ++k)); do cat "$tmp/report.$k"; done
passed="$(cat "$tmp"/report.* | grep -c '^ok ')"
failed="$(cat "$tmp"/report.* | grep -vc '^ok ')"  # FAIL lines, and anything else a check printed
echo "bench flags: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
