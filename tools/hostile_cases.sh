#!/usr/bin/env bash
# Issue 26 "Never touch what is not ours": every case of the issue, run as a new user would, each
# in its own temporary folder. Prints per case the command, the exit code, the first stderr line
# (and a traceback's last) and what became of the user's files.
#
#   tools/hostile_cases.sh REPO        (PY=python to use; default /work/main/.venv/bin/python)
#
# The cases run on a copy of REPO (no .git, no runs/), so that --install and the default runs/
# folder write into the copy, never into REPO. Cases 3, 5 and part of 7 belong to other fixes;
# they are here so that one script covers the issue.
set -u
REPO=$(cd "${1:?usage: tools/hostile_cases.sh REPO}" && pwd)
PY=${PY:-/work/main/.venv/bin/python}
WORK=$(mktemp -d /tmp/hostile.XXXXXX)
BG=""  # a run started in the background
cleanup() {
    if [ -n "$BG" ]; then kill "$BG" 2>/dev/null; wait "$BG" 2>/dev/null; fi
    rm -rf "$WORK"
}
trap cleanup EXIT
mkdir "$WORK/repo"
tar -C "$REPO" --exclude=./.git --exclude=./runs --exclude=./.venv -cf - . | tar -C "$WORK/repo" -xf -
export PYTHONPATH="$WORK/repo"
echo "repo: $REPO ($(git -C "$REPO" log -1 --format=%h 2>/dev/null || echo '?')), python: $PY"

SHORT='duration_s = 0.05
seed = 0
[arena]
size_m = [1.0, 1.0]
[[insects]]
name = "a"
x_m = 0.0
y_m = 0.0
drive = "cpg"
[insects.cpg]
step_frequency_hz = 6.0
[outputs]
plot = false
'
LONG=${SHORT/duration_s = 0.05/duration_s = 600.0}

start() {  # start <id> <what>: a new case in a new folder ($C) holding s.toml and long.toml
    C="$WORK/$1"
    mkdir -p "$C"
    printf '%s' "$SHORT" >"$C/s.toml"
    printf '%s' "$LONG" >"$C/long.toml"
    printf '\n== %s: %s\n' "$1" "$2"
}

run() {  # run ARGS...: the CLI in $C (T seconds at most), then its exit code and stderr
    echo "\$ python -m cyborgsim $*"
    local t0=$SECONDS
    (cd "$C" && timeout "${T:-120}" "$PY" -m cyborgsim "$@") >"$C/.stdout" 2>"$C/.stderr"
    local rc=$?
    local first last
    first=$(messages "$C/.stderr" | head -1)
    last=$(messages "$C/.stderr" | tail -1)
    echo "exit $rc after $((SECONDS - t0)) s${T:+ (limit $T s)}"
    echo "stderr: ${first:-<none>}"
    if [ "$last" != "$first" ]; then echo "  last stderr line: $last"; fi
}

messages() {  # messages FILE: its non-empty lines, progress bars left out
    tr '\r' '\n' <"$1" | grep -v '^[[:space:]]*$' | grep -v '[0-9]%|' | cut -c1-300
}

show() {  # show NAME...: what each user's file or folder in $C is now
    local f
    for f in "$@"; do
        if [ -L "$C/$f" ]; then echo "  $f: symlink -> $(readlink "$C/$f")"
        elif [ -f "$C/$f" ]; then echo "  $f: file, content: $(head -c 80 "$C/$f" | tr '\n' '|')"
        elif [ -d "$C/$f" ]; then echo "  $f/: $(cd "$C/$f" && find . -type f | sort | head -8 | tr '\n' ' ')"
        else echo "  $f: absent"; fi
    done
}

wait_for() {  # wait_for PATH: until it exists (60 s at most)
    local i
    for i in $(seq 600); do [ -e "$1" ] && return 0; sleep 0.1; done
    echo "  (waited 60 s for $1)"
}

background() {  # background ARGS...: start a run in $C, in the background ($BG)
    (cd "$C" && exec "$PY" -m cyborgsim "$@") >"$C/.bg-stdout" 2>"$C/.bg-stderr" &
    BG=$!
    echo "\$ python -m cyborgsim $* &   (a run in the background, pid $BG)"
}

stop_background() {  # Ctrl-C to the background run; its exit code
    kill -INT "$BG"
    wait "$BG"
    echo "background run stopped with Ctrl-C: exit $? ($(messages "$C/.bg-stderr" | tail -1))"
    BG=""
}

echo
echo "### 1. a user's file named like the lock"
start 1a "a user's results.lock beside --out results"
echo "my notes" >"$C/results.lock"
run scenario s.toml --out results
show results.lock results
start 1b "the same, and the run is refused (results/ is not empty)"
echo "my notes" >"$C/results.lock"
mkdir "$C/results" && echo "mine" >"$C/results/keep.txt"
run scenario s.toml --out results
show results.lock results
start 1c "results.lock is a symlink to the user's mine.txt"
echo "my data" >"$C/mine.txt"
ln -s mine.txt "$C/results.lock"
run scenario s.toml --out results
show results.lock mine.txt
start 1d "results.lock is a user's folder"
mkdir "$C/results.lock" && echo "mine" >"$C/results.lock/notes.txt"
run scenario s.toml --out results
show results.lock
start 1e "a lock left by a killed run of ours (dead pid) is taken over"
dead=$(sh -c 'echo $$')
echo "cyborgsim output lock pid $dead" >"$C/results.lock"
run scenario s.toml --out results
show results.lock results

echo
echo "### 2. a live run's staging folder or lock as --out"
start 2a "run A --out X is going; run B --out X.partial; then A is stopped with Ctrl-C"
background scenario long.toml --out X
wait_for "$C/X.partial"
sleep 1
run scenario s.toml --out X.partial
stop_background
show X X.partial X.partial.partial
echo "  X/summary.json (B wrote a 0.05 s walk, A an interrupted one): $(grep -o '"duration_s": [0-9.e-]*\|"interrupted": [a-z]*' "$C/X/summary.json" 2>/dev/null | tr '\n' ' ')"
start 2b "run A --out X is going; run B --out X.partial/sub and --out X.lock and --out X/sub"
background scenario long.toml --out X
wait_for "$C/X.partial"
run scenario s.toml --out X.partial/sub
run scenario s.toml --out X.lock
run scenario s.toml --out X/sub
stop_background
show X X.partial X.lock
start 2c "the same rule for train: --out X.partial while run X is going"
background scenario long.toml --out X
wait_for "$C/X.partial"
T=60 run train classifier --scenes 10 --out X.partial
stop_background
show X X.partial

start 2d "a scenario whose name climbs out of runs/ (no --out: the default folder)"
printf 'name = "x/../../../escaped"\n%s' "$SHORT" >"$C/climb.toml"
run scenario climb.toml
echo "  written: $(cd "$WORK" && find . -name 'summary.json' -path '*escaped*' | tr '\n' ' ')"

echo
echo "### 4. Ctrl-C at start-up of study search (runner study)"
for d in 0.3 1.0 2.0 3.0; do
    start "4-$d" "Ctrl-C $d s after the start"
    t0=$(date +%s.%N)
    (cd "$C" && exec "$PY" -m cyborgsim study search --trials 2 --workers 1 --out S) \
        >"$C/.stdout" 2>"$C/.stderr" &
    pid=$!
    sleep "$d"
    kill -INT "$pid"
    # a lost Ctrl-C would let it run on: stop it after 180 s
    (sleep 180; kill -TERM "$pid" 2>/dev/null) & guard=$!
    wait "$pid"; rc=$?
    kill "$guard" 2>/dev/null; wait "$guard" 2>/dev/null
    echo "\$ python -m cyborgsim study search --trials 2 --workers 1 --out S  (SIGINT at $d s)"
    echo "exit $rc after $(echo "$(date +%s.%N) - $t0" | bc | cut -c1-5) s"
    echo "stderr: $(messages "$C/.stderr" | head -1)"
    echo "  tracebacks / ignored exceptions: $(grep -c 'Traceback\|Exception ignored' "$C/.stderr")"
done

echo
echo "### 6. train classifier --install of a coin flip"
start 6 "--scenes 10 --install (the shipped model in the copy's controllers/data)"
data="$WORK/repo/controllers/data"
before=$(sha256sum "$data/human_classifier.npz" | cut -c1-12)
T=300 run train classifier --scenes 10 --install --out T
echo "  shipped model: $before before, $(sha256sum "$data/human_classifier.npz" | cut -c1-12) after; " \
     "validation 0.5-1.5 m in its manifest: $("$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))['accuracy']['by_band']['0.5-1.5'])" "$data/human_classifier.manifest.json")"
echo "  data folder: $(ls "$data" | tr '\n' ' ')"

echo
echo "### 7. --out that is no folder to make"
start 7 "--out /, '', ., .."
for out in / "" . ..; do run scenario s.toml --out "$out"; done
show s.toml

echo
echo "### 8. resuming into a partial folder made with other options"
start 8 "study strategies --hours 0.3 stopped with Ctrl-C, then --hours 0.2 into the same --out"
(cd "$C" && exec "$PY" -m cyborgsim study strategies --trials 2 --hours 0.3 --workers 1 --out R) \
    >"$C/.stdout" 2>"$C/.stderr" &
pid=$!
for i in $(seq 600); do ls "$C"/R.partial/trials/*.json >/dev/null 2>&1 && break; sleep 0.1; done
kill -INT "$pid"; wait "$pid"
echo "first run (--hours 0.3) stopped with Ctrl-C: exit $?, $(ls "$C"/R.partial/trials | wc -l) files in R.partial/trials"
T=300 run study strategies --trials 2 --hours 0.2 --workers 1 --out R
show R R.partial

echo
echo "### 3, 5, 7 (other parts of issue 26, fixed elsewhere; informative)"
start 3a "several people in a search scene (victim error)"
sed 's/^duration_s = 900.0.*/duration_s = 2.0/' "$WORK/repo/scenarios/indoor.toml" >"$C/two-people.toml"
printf '\n[[objects]]\nkind = "person_standing"\nname = "second"\nx_m = -1.5\ny_m = 2.5\n' >>"$C/two-people.toml"
T=120 run scenario two-people.toml --out P
start 3b "two searchers in one scene"
sed 's/^duration_s = 900.0.*/duration_s = 2.0/' "$WORK/repo/scenarios/indoor.toml" >"$C/two.toml"
printf '\n[[insects]]\nname = "second"\nx_m = 1.5\ny_m = -2.5\ntracking = true\ncamera = true\n[insects.controller]\nkind = "search"\n' >>"$C/two.toml"
T=120 run scenario two.toml --out P
start 5a "study natural --minutes 1e-9"
T=120 run study natural --minutes 1e-9 --insects 1 --workers 1 --out N
start 5b "study search --scenario walk"
T=120 run study search --scenario walk --trials 1 --workers 1 --out N
start 7a "duplicate object names"
printf '%s\n[[objects]]\nkind = "oven"\nname = "o"\nx_m = 0.3\ny_m = 0.3\n[[objects]]\nkind = "oven"\nname = "o"\nx_m = -0.3\ny_m = 0.3\n' \
    "${SHORT/size_m = \[1.0, 1.0\]/size_m = [2.0, 2.0]}" >"$C/dup.toml"
run scenario dup.toml --out D
start 7b "an empty profile file"
: >"$C/empty.json"
printf '%s' "${SHORT/drive = \"cpg\"/drive = \"cpg\"
profile_file = \"empty.json\"}" >"$C/prof.toml"
run scenario prof.toml --out D
start 7c "a folder and /dev/null as the scenario"
mkdir "$C/folder"
run scenario folder --out D
run scenario /dev/null --out D
start 7d "surface_c = true"
printf '%s\n[[objects]]\nkind = "oven"\nname = "o"\nx_m = 0.6\ny_m = 0.6\nparams = { surface_c = true }\n' \
    "${SHORT/size_m = \[1.0, 1.0\]/size_m = [2.0, 2.0]}" >"$C/bool.toml"
run scenario bool.toml --out D
