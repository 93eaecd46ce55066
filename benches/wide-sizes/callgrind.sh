#!/bin/sh
# Instructions per particle-step under callgrind (AVX2 path), for each packing with size-class
# grids and with one grid (--one-grid, as before the classes): the difference of a LONG and a
# SHORT run over the difference of their particle-steps (it removes the set-up).
#   benches/wide-sizes/callgrind.sh DIR [SHORT LONG]
# DIR holds the samples from benches/wide-sizes/run.sh (or make_packings.py and import).
set -e
dir=$1; short=${2:-100}; long=${3:-300}
g=${GRAINFALL:-target/release/grainfall}
ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'; }
for k in bimodal lognormal mono; do
  for mode in classes one-grid; do
    flag=; [ $mode = one-grid ] && flag=--one-grid
    a=$(ir $g bench --sample "$dir/$k.sample" --steps $short --simd avx2 $flag)
    b=$(ir $g bench --sample "$dir/$k.sample" --steps $long --simd avx2 $flag)
    n=$($g bench --sample "$dir/$k.sample" --steps 1 --json | sed 's/.*"particles":\([0-9]*\).*/\1/')
    echo "$k $mode $(( (b - a) / (n * (long - short)) )) instructions per particle-step ($a, $b)"
  done
done
