#!/usr/bin/env bash
# Whole-process timings as users run the tool (issue #19): `import` of every gait C3D file of
# ../shared/data (MB/s of C3D), `process` with the default stages of each imported file
# (frames/s of /markers), `batch -j 1` and `-j 2` over the same files (their ratio), peak RSS of
# the largest `process`, and whether `-j 1` and `-j 2` wrote the same bytes. Every figure is the
# sum over all files of one process per file, from the release binary. Peak RSS is also given for
# the largest gait C3D file against its decoded session (the Session's sample arrays: 34 B per
# point sample, 98 B per plate sample, 8 B per analog sample, from `info --json`). With SO=1 the
# static-optimisation figures of `cargo bench --features bench --bench muscles` (one run: clarabel, the solver
# before, and the active-set solver, in limb-frames/s) are added. A table closes the output.
#
#   scripts/time-gait.sh [BIN] [BASELINE_BIN]
#
# BIN defaults to target/release/biomcap. With BASELINE_BIN (e.g. a release build of an older
# commit) the same runs are made with it in the same invocation, and ratios new/baseline are
# printed: on a shared machine only figures from the same run compare.
# REPEAT=N (default 3) runs each step N times and keeps the fastest; LIMIT=N takes only the first
# N files (a quick check of the script).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/target/release/biomcap}"
base="${2:-}"
repeat="${REPEAT:-3}"
data="$root/../shared/data"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# The gait recordings: every C3D under gait/ (biomechZoo, opensim-core, Schreiber-Moissenet) and
# the Plug-in Gait walking trials (PiG_Motion*).
mapfile -t files < <(cd "$data" && { find gait -iname '*.c3d'; find c3d/vicon-pig -iname 'PiG_Motion*.c3d'; } | LC_ALL=C sort)
if [ -n "${LIMIT:-}" ]; then files=("${files[@]:0:$LIMIT}"); fi
bytes=0
for f in "${files[@]}"; do bytes=$((bytes + $(stat -c %s "$data/$f"))); done
printf 'files: %d gait C3D, %.1f MB; load average: %s\n' "${#files[@]}" "$(echo "$bytes / 1000000" | bc -l)" \
  "$(cut -d' ' -f1-3 /proc/loadavg)"
# The largest file, for the peak-RSS figure against its decoded session.
largest=""
for f in "${files[@]}"; do
  if [ -z "$largest" ] || [ "$(stat -c %s "$data/$f")" -gt "$(stat -c %s "$data/$largest")" ]; then largest=$f; fi
done

# Fastest of $repeat runs of "$@": "wall cpu" (s; cpu = user + system of the process and its
# children). On a shared machine the CPU time is the steadier figure: another engineer's build
# stretches wall time but not ours.
best() {
  local bw="" bc="" w c
  for _ in $(seq "$repeat"); do
    /usr/bin/time -o "$work/time" -f '%e %U %S' "$@" >/dev/null 2>&1
    read -r w u s < <(tail -1 "$work/time")
    c=$(echo "$u + $s" | bc -l)
    if [ -z "$bw" ] || [ "$(echo "$w < $bw" | bc -l)" = 1 ]; then bw=$w; fi
    if [ -z "$bc" ] || [ "$(echo "$c < $bc" | bc -l)" = 1 ]; then bc=$c; fi
  done
  echo "$bw $bc"
}
# /markers frames of an MCAP file (from `info --json`).
frames() {
  "$bin" info --json "$1" | awk '/"topic": "\/markers"/ {m=1} m && /"messages":/ {gsub(/[^0-9]/, ""); print; exit}'
}

run_set() { # label binary
  local label="$1" b="$2" ti=0 tp=0 ci=0 cp=0 nframes=0 peak=0 peakfile="" i=0 w c
  mkdir -p "$work/$label"
  for f in "${files[@]}"; do
    i=$((i + 1))
    local raw="$work/$label/$i.mcap" out="$work/$label/$i.derived.mcap"
    read -r w c < <(best "$b" import "$data/$f" -o "$raw" --force)
    ti=$(echo "$ti + $w" | bc -l); ci=$(echo "$ci + $c" | bc -l)
    "$b" import "$data/$f" -o "$raw" --force >/dev/null 2>&1
    read -r w c < <(best "$b" process "$raw" -o "$out" --force)
    tp=$(echo "$tp + $w" | bc -l); cp=$(echo "$cp + $c" | bc -l)
    local n
    n=$(frames "$raw")
    nframes=$((nframes + ${n:-0}))
    local kb
    /usr/bin/time -o "$work/rss" -f '%M' "$b" process "$raw" -o "$out" --force >/dev/null 2>&1
    kb=$(tail -1 "$work/rss")
    if [ "${kb:-0}" -gt "$peak" ]; then peak=$kb; peakfile=$f; fi
  done
  printf '%s import:  %7.2f s  %7.1f MB/s of C3D; CPU %7.2f s  %7.1f MB/s\n' "$label" "$ti" \
    "$(echo "$bytes / $ti / 1000000" | bc -l)" "$ci" "$(echo "$bytes / $ci / 1000000" | bc -l)"
  printf '%s process: %7.2f s  %7.0f frames/s; CPU %7.2f s  %7.0f frames/s (%d frames)\n' "$label" "$tp" \
    "$(echo "$nframes / $tp" | bc -l)" "$cp" "$(echo "$nframes / $cp" | bc -l)" "$nframes"
  printf '%s process peak RSS: %.1f MiB (%s)\n' "$label" "$(echo "$peak / 1024" | bc -l)" "$peakfile"
  # Peak RSS of `process` on the largest file (fastest-run convention does not apply: the lowest
  # of $repeat runs) and its decoded session size.
  local raw="$work/$label/largest.mcap" lkb="" k
  "$b" import "$data/$largest" -o "$raw" --force >/dev/null 2>&1
  for _ in $(seq "$repeat"); do
    /usr/bin/time -o "$work/rss" -f '%M' "$b" process "$raw" -o "$work/$label/largest.derived.mcap" --force >/dev/null 2>&1
    k=$(tail -1 "$work/rss")
    if [ -z "$lkb" ] || [ "$k" -lt "$lkb" ]; then lkb=$k; fi
  done
  local decoded
  decoded=$(decoded_bytes "$raw")
  printf '%s process peak RSS on %s: %.1f MiB; decoded session %.1f MiB; ratio %.2fx\n' "$label" "$largest" \
    "$(echo "$lkb / 1024" | bc -l)" "$(echo "$decoded / 1048576" | bc -l)" "$(echo "$lkb * 1024 / $decoded" | bc -l)"
  eval "${label}_import=$ti; ${label}_process=$tp; ${label}_cimport=$ci; ${label}_cprocess=$cp; ${label}_frames=$nframes; ${label}_rss=$lkb; ${label}_decoded=$decoded"
}

# Bytes of the sample arrays of the session in an MCAP file (see the header).
decoded_bytes() {
  "$bin" info --json "$1" | jq '[.channels[] |
    if .schema == "biomcap.v1.PointFrame" then .messages * (.items // 0) * 34
    elif .schema == "biomcap.v1.ForcePlateFrame" then .samples * 98
    elif .schema == "biomcap.v1.AnalogBlock" then .samples * 8
    else 0 end] | add'
}

batch_set() { # label binary
  local label="$1" b="$2"
  local tree="$work/tree"
  if [ ! -d "$tree" ]; then
    mkdir -p "$tree"
    (cd "$data" && cp --parents "${files[@]}" "$tree/")
  fi
  local t1 t2 c1 c2
  read -r t1 c1 < <(best bash -c "rm -rf '$work/$label-j1'; '$b' batch '$tree' -o '$work/$label-j1' -j 1")
  read -r t2 c2 < <(best bash -c "rm -rf '$work/$label-j2'; '$b' batch '$tree' -o '$work/$label-j2' -j 2")
  local same=no
  if diff -rq -x summary.json -x summary.csv -x '*.html' "$work/$label-j1" "$work/$label-j2" >/dev/null 2>&1; then same=yes; fi
  printf '%s batch: -j 1 %.2f s (CPU %.2f s), -j 2 %.2f s (CPU %.2f s), ratio %.2fx; same bytes with -j 1 and -j 2: %s\n' \
    "$label" "$t1" "$c1" "$t2" "$c2" "$(echo "$t1 / $t2" | bc -l)" "$same"
  eval "${label}_batch=$(echo "$t1 / $t2" | bc -l)"
}

run_set new "$bin"
if [ -n "$base" ]; then
  run_set base "$base"
  printf 'ratios new/baseline: import %.2fx faster, process %.2fx faster\n' \
    "$(echo "$base_import / $new_import" | bc -l)" "$(echo "$base_process / $new_process" | bc -l)"
fi
batch_set new "$bin"
if [ -n "$base" ]; then batch_set base "$base"; fi

so_line=""
if [ "${SO:-0}" = 1 ]; then
  so_line=$(cd "$root" && cargo bench --features bench --bench muscles -- --test 2>/dev/null | grep '^muscles on' || true)
  echo "$so_line"
fi

# The issue's table: before (BASELINE_BIN) and after (BIN), same run.
mbs() { echo "$bytes / $1 / 1000000" | bc -l; }
fps() { echo "$1 / $2" | bc -l; }
echo
printf 'wall-clock figures, fastest of %d runs (CPU = user + system, fastest of the same runs)\n' "$repeat"
printf '| step | before | after | target |\n|---|---|---|---|\n'
b_imp="—"; b_proc="—"; b_batch="—"; b_rss="—"
if [ -n "$base" ]; then
  b_imp=$(printf '%.1f MB/s (CPU %.1f)' "$(mbs "$base_import")" "$(mbs "$base_cimport")")
  b_proc=$(printf '%.0f frames/s (CPU %.0f)' "$(fps "$base_frames" "$base_process")" "$(fps "$base_frames" "$base_cprocess")")
  b_batch=$(printf '%.2fx' "$base_batch")
  b_rss=$(printf '%.1f MiB = %.2fx' "$(echo "$base_rss / 1024" | bc -l)" "$(echo "$base_rss * 1024 / $base_decoded" | bc -l)")
fi
printf '| import, whole process | %s | %.1f MB/s (CPU %.1f) | >= 100 MB/s |\n' "$b_imp" "$(mbs "$new_import")" "$(mbs "$new_cimport")"
printf '| process, default stages, whole process | %s | %.0f frames/s (CPU %.0f) | >= 10 k frames/s |\n' "$b_proc" \
  "$(fps "$new_frames" "$new_process")" "$(fps "$new_frames" "$new_cprocess")"
if [ -n "$so_line" ]; then
  so_before=$(echo "$so_line" | sed -n 's/.*clarabel \([0-9]*\) frames\/s.*/\1/p')
  so_after=$(echo "$so_line" | sed -n 's/.*active set \([0-9]*\) frames\/s.*/\1/p')
  printf '| static optimisation (bench muscles) | %s limb-frames/s (clarabel) | %s limb-frames/s (active set) | >= 100 k |\n' "$so_before" "$so_after"
fi
printf '| batch -j 2 vs -j 1 | %s | %.2fx | >= 1.9x |\n' "$b_batch" "$new_batch"
printf '| peak RSS of process on %s vs decoded session | %s | %.1f MiB = %.2fx | <= 3x |\n' "$largest" "$b_rss" \
  "$(echo "$new_rss / 1024" | bc -l)" "$(echo "$new_rss * 1024 / $new_decoded" | bc -l)"
