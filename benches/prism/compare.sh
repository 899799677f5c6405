#!/usr/bin/env bash
# opq side by side with PRISM: the same product MDP, the same query.
#
# For each case and threshold ε it exports the product with `opq export --to prism`
# (product.tra .lab .sta and the exact query in product.props), times
#   - opq:   `opq compile FILE --threshold ε` (whole compile, release; best of OPQ_REPEAT),
#   - PRISM: the .props query on the imported explicit product, with PRISM's default
#            multi-objective method (value iteration) and with `-lp` (PRISM_METHODS),
# and prints a markdown table: values (opq's is exact and checked), opq's wall and CPU
# (user + system) time, PRISM's model-checking time (its "Time for model checking"), its
# wall time and its CPU time (JVM start, import and model building included). On a
# loaded machine the CPU times are the fairer comparison. Never part of CI.
#
# Environment:
#   PRISM          PRISM's launcher (default /work/prism/prism/bin/prism)
#   OPQ            opq's binary (default target/release/opq of this checkout)
#   CASES          "FILE[:VARIANT] ..." (default examples/power_plant.opq
#                  examples/power_plant_transparency.opq)
#   THRESHOLDS     default "0.4 0.6 0.8"
#   PRISM_METHODS  default "vi" (PRISM's default); "vi lp" adds -lp (lp_solve: it had not
#                  finished the power plant after 10 minutes here)
#   PRISM_TIMEOUT  seconds per PRISM run (default 600); a row then says "timeout"
#   PRISM_MEM      PRISM's -javamaxmem and -cuddmaxmem (default 8g)
#   PRISM_FLAGS    more PRISM options for every run, e.g. "-sparse" or "-epsilon 1e-8"
#                  ("-explicit" refuses multi-objective queries on MDPs)
#   OPQ_REPEAT     opq runs per row, the fastest kept (default 3)
#   PRISM_REPEAT   PRISM runs per row, the fastest kept (default 1)
#   KEEP           a directory to keep the exported files and PRISM's logs in
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
PRISM=${PRISM:-/work/prism/prism/bin/prism}
OPQ=${OPQ:-$here/target/release/opq}
CASES=${CASES:-"$here/examples/power_plant.opq $here/examples/power_plant_transparency.opq"}
THRESHOLDS=${THRESHOLDS:-"0.4 0.6 0.8"}
PRISM_METHODS=${PRISM_METHODS:-vi}
PRISM_TIMEOUT=${PRISM_TIMEOUT:-600}
PRISM_MEM=${PRISM_MEM:-8g}
read -r -a extra <<< "${PRISM_FLAGS:-}"
OPQ_REPEAT=${OPQ_REPEAT:-3}
PRISM_REPEAT=${PRISM_REPEAT:-1}
[ -x "$OPQ" ] || { echo "no opq at $OPQ (cargo build --release, or set OPQ)" >&2; exit 2; }
[ -x "$PRISM" ] || { echo "no PRISM at $PRISM (set PRISM)" >&2; exit 2; }
work=${KEEP:-$(mktemp -d)}
mkdir -p "$work"
[ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT


echo "PRISM: $("$PRISM" -version 2>/dev/null | grep -m1 -i version || echo unknown); opq: $("$OPQ" --version)"
echo "PRISM options: -mdp ${PRISM_FLAGS:-} (methods: $PRISM_METHODS), -javamaxmem $PRISM_MEM, timeout $PRISM_TIMEOUT s"
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg) at start; opq best of $OPQ_REPEAT, PRISM best of $PRISM_REPEAT"
echo
head="| scenario | product states | ε | opq value | opq wall s | opq CPU s |"
rule="|---|---|---|---|---|---|"
for m in $PRISM_METHODS; do head+=" PRISM $m value | PRISM $m check s | PRISM $m wall s | PRISM $m CPU s |"; rule+="---|---|---|---|"; done
echo "$head"; echo "$rule"
for case in $CASES; do
  file=${case%%:*}; variant=; [ "$case" != "$file" ] && variant=${case#*:}
  vopt=(); [ -n "$variant" ] && vopt=(--variant "$variant")
  name=$(basename "$file" .opq)${variant:+ --variant $variant}
  for eps in $THRESHOLDS; do
    dir="$work/$(basename "$file" .opq)${variant:+_$variant}_$eps"
    mkdir -p "$dir"
    "$OPQ" export "$file" "${vopt[@]}" --threshold "$eps" --to prism "$dir" 2>/dev/null
    states=$(head -1 "$dir/product.tra" | cut -d' ' -f1)
    query=$(grep -m1 '^multi' "$dir/product.props")
    best=; cpu=; value=
    for _ in $(seq "$OPQ_REPEAT"); do
      /usr/bin/time -o "$dir/opq.time" -f "%e %U %S" "$OPQ" compile "$file" "${vopt[@]}" --threshold "$eps" \
        --format json -o "$dir/opq.json" 2>/dev/null
      value=$(jq -r '.results[0].value' "$dir/opq.json")
      read -r w u k < "$dir/opq.time"
      if [ -z "$best" ] || awk -v a="$w" -v b="$best" 'BEGIN { exit !(a < b) }'; then
        best=$w; cpu=$(awk -v u="$u" -v k="$k" 'BEGIN { printf "%.2f", u + k }')
      fi
    done
    row="| $name | $states | $eps | $(printf '%.6f' "$value") | $best | $cpu |"
    for m in $PRISM_METHODS; do
      flags=(); [ "$m" = lp ] && flags=(-lp)
      pv=; pc=; pw=; pu=
      for _ in $(seq "$PRISM_REPEAT"); do
        log="$dir/prism_$m.log"
        if /usr/bin/time -o "$dir/prism.time" -f "%e %U %S" timeout "$PRISM_TIMEOUT" "$PRISM" -javamaxmem "$PRISM_MEM" -cuddmaxmem "$PRISM_MEM" \
            -importtrans "$dir/product.tra" -importlabels "$dir/product.lab" -importstates "$dir/product.sta" \
            -mdp "${extra[@]}" "${flags[@]}" -pf "$query" > "$log" 2>&1; then
          read -r w u k < "$dir/prism.time"
          v=$(grep -m1 '^Result:' "$log" | awk '{print $2}')
          c=$(grep -m1 'Time for model checking:' "$log" | awk '{print $5}')
          if [ -z "$v" ]; then pv="error: $(grep -m1 -i error "$log" | cut -c1-60)"; break; fi
          if [ -z "$pw" ] || awk -v a="$w" -v b="$pw" 'BEGIN { exit !(a < b) }'; then
            pv=$v; pc=$c; pw=$w; pu=$(awk -v u="$u" -v k="$k" 'BEGIN { printf "%.2f", u + k }')
          fi
        else
          pv="timeout ($PRISM_TIMEOUT s)"; pc=; pw=; pu=; grep -qi 'error' "$log" && pv="error: $(grep -m1 -i error "$log" | cut -c1-60)"
          break
        fi
      done
      row+=" $pv | ${pc:-—} | ${pw:-—} | ${pu:-—} |"
    done
    echo "$row"
  done
done
echo
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
