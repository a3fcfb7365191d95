#!/usr/bin/env bash
# The rows a refactoring must leave bit for bit unchanged (wall times aside): the CI campaign,
# the three paper campaigns and a 24-run shard of the dispersion campaign.
#
#   analysis/behaviour_kept.sh run BIN OUT       # fly them with the binary BIN into OUT/<name>
#   analysis/behaviour_kept.sh compare OLD NEW   # analysis/same_rows.py on each pair
#
# e.g. before a change: build, `run target/release/reentry /tmp/before` (about 2 min on two
# cores); after it: `run target/release/reentry /tmp/after`, then `compare /tmp/before /tmp/after`.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/.."
cases=(
  "ci_coefficient_error campaigns/ci_coefficient_error.toml"
  "paper_normal campaigns/paper_normal.toml"
  "paper_coefficient_error campaigns/paper_coefficient_error.toml"
  "paper_online_replan campaigns/paper_online_replan.toml"
  "dispersion_0_42 campaigns/dispersion.toml --shard 0/42"
)
case "${1:-}" in
  run)
    bin="$2"; out="$3"
    mkdir -p "$out"
    for c in "${cases[@]}"; do
      set -- $c
      name="$1"; shift
      file="$1"; shift
      rm -rf "${out:?}/$name"
      "$bin" run "$root/$file" --out "$out/$name" "$@" >/dev/null
      echo "flew $name"
    done
    ;;
  compare)
    old="$2"; new="$3"
    status=0
    for c in "${cases[@]}"; do
      set -- $c
      python3 "$here/same_rows.py" "$old/$1" "$new/$1" || status=1
    done
    exit $status
    ;;
  *)
    sed -n 2,9p "$0" >&2
    exit 2
    ;;
esac
