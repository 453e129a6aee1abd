#!/usr/bin/env bash
# Mutation testing of the control laws with cargo-mutants: each mutant (an operator swapped, a
# sign deleted, a function body replaced by a default) is built and run against the tests that
# check the laws' formulas, and must make one of them fail. Not run by CI: on 2 cores the rate
# laws' 211 mutants (ecaa.rs and new_scheme.rs) take about 70 minutes.
#
#   scripts/mutants.sh                                   # every file of src/control/
#   scripts/mutants.sh src/control/rate/new_scheme.rs    # only these files
#   scripts/mutants.sh src/control/rate/                 # or directories
#   scripts/mutants.sh src/control/rate/*.rs -- -F update   # extra cargo-mutants options after --
#
# Two passes over the same output directory:
#   1. every mutant against the integration tests of the laws: `lyapunov` (ECAA's and the new
#      scheme's exact energy balances), `new_scheme_update` (finite differences through
#      `NewScheme::evaluate`), `adaptation` (closed loop: adaptive beats the same law with zero
#      adaptation gains, estimates converge), `closed_loop` (tracking bounds) and
#      `baseline_laws` (the ASMC and PID laws against their formulas). These link
#      against the library built once, so a mutant costs about 30 s (20 s build, 10 s tests).
#   2. `--iterate`: only the mutants pass 1 missed, again with the library's unit tests
#      (`--lib` compiles the crate a second time, in its test configuration, which is why it is
#      not in pass 1) and the projection and safety tests of the rate loop (`rate_projection`,
#      `rate_safety`, `rate_guard`) added.
# What is still listed in missed.txt after pass 2 survived every test.
#
# Builds use the `mutants` profile of Cargo.toml (incremental, no LTO, opt-level 1). By default
# the tree is copied to a scratch directory with the warm target/ (its first build recompiles
# the workspace, a few minutes); MUTANTS_IN_PLACE=1 mutates this checkout instead, which is
# faster but leaves a mutated file behind if interrupted (`git checkout src/` repairs it).
# MUTANTS_TIMEOUT (default 120 s) limits each test run, MUTANTS_BUILD_TIMEOUT (default 900 s)
# each build. The results land in target/mutants/mutants.out/ (caught.txt, missed.txt,
# timeout.txt, unviable.txt).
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

# The target selection goes to every cargo invocation (-C), so that the build phase of each
# mutant (`cargo test --no-run`) builds these test binaries only, not all of the package's.
law_tests=(--test lyapunov --test new_scheme_update --test adaptation --test closed_loop --test baseline_laws)
cargo_args() {
    for t in "$@"; do
        printf '%s\n' "--cargo-arg=$t"
    done
}

place=(--copy-target=true)
[[ ${MUTANTS_IN_PLACE:-0} == 1 ]] && place=(--in-place)

run() {
    mkdir -p target/mutants
    cargo mutants \
        --package autopilot --test-package autopilot \
        "${files[@]}" \
        --profile mutants "${place[@]}" --baseline=skip --no-shuffle \
        --timeout "${MUTANTS_TIMEOUT:-120}" --build-timeout "${MUTANTS_BUILD_TIMEOUT:-900}" \
        --output target/mutants \
        "$@" \
        "${extra[@]}"
}

# cargo-mutants exits non-zero when a mutant is missed; pass 2 is what decides.
mapfile -t pass1 < <(cargo_args "${law_tests[@]}")
run "${pass1[@]}" || true
mapfile -t pass2 < <(cargo_args --lib "${law_tests[@]}" --test rate_projection --test rate_safety --test rate_guard)
run --iterate "${pass2[@]}"
