#!/usr/bin/env bash
# Mutation testing of the control laws with cargo-mutants: each mutant (an operator swapped, a
# sign deleted, a function body replaced by a default) is built and run against the tests that
# check the laws' formulas, and must make one of them fail. Not run by CI: on 2 cores a single
# file of src/control/rate/ takes hours.
#
#   scripts/mutants.sh                                   # every file of src/control/
#   scripts/mutants.sh src/control/rate/new_scheme.rs    # only these files
#   scripts/mutants.sh src/control/rate/                 # or directories
#   scripts/mutants.sh src/control/rate/*.rs -- -F update   # extra cargo-mutants options after --
#
# The test set kills mutants fast: the lib's unit tests, `lyapunov` (ECAA's and the new
# scheme's exact energy balances), `new_scheme_update` (finite differences through
# `NewScheme::evaluate`), `adaptation` (closed loop: estimates converge, adaptive beats fixed
# gains) and `closed_loop` (tracking bounds), in the release profile (opt-level 2 with thin LTO:
# the closed-loop tests dominate, and run several times faster than unoptimized). Override the
# set with MUTANTS_TESTS="--lib --test lyapunov". The warm target/ is copied to the scratch
# tree, one job at a time (-j 1; two parallel builds do not fit in the memory of a small VM),
# tests limited to MUTANTS_TIMEOUT seconds (default 600), builds to MUTANTS_BUILD_TIMEOUT
# (default 3600: the first mutant's build rebuilds the scratch copy from scratch, as cargo finds
# the copied artifacts stale; about 15 minutes on a loaded 2-core VM). The results land in
# target/mutants/mutants.out/ (caught.txt, missed.txt, timeout.txt, unviable.txt).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! cargo mutants --version >/dev/null 2>&1; then
    cargo install cargo-mutants --locked
fi

files=()
extra=()
while (($#)); do
    if [[ $1 == -- ]]; then
        shift
        extra=("$@")
        break
    fi
    if [[ -d $1 ]]; then
        files+=(--file "${1%/}/**/*.rs")
    else
        files+=(--file "$1")
    fi
    shift
done
((${#files[@]})) || files=(--file 'src/control/**/*.rs')

read -r -a tests <<<"${MUTANTS_TESTS:---lib --test lyapunov --test new_scheme_update --test adaptation --test closed_loop}"
# The target selection goes to every cargo invocation (-C), so that the build phase of each
# mutant (`cargo test --no-run`) builds these test binaries only, not all of the package's.
targets=()
for t in "${tests[@]}"; do
    targets+=("--cargo-arg=$t")
done
timeout=${MUTANTS_TIMEOUT:-600}
build_timeout=${MUTANTS_BUILD_TIMEOUT:-3600}

mkdir -p target/mutants
exec cargo mutants \
    --package autopilot --test-package autopilot \
    "${files[@]}" \
    --profile release --copy-target=true --baseline=skip \
    --jobs 1 --timeout "$timeout" --build-timeout "$build_timeout" \
    --output target/mutants \
    "${targets[@]}" \
    "${extra[@]}"
