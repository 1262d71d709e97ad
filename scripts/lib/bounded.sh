# Shared by scripts/test.sh and scripts/test_torch.sh: the step banner, and
# `bounded SECONDS WHAT COMMAND...`, which runs COMMAND, killed after SECONDS
# (and SIGKILLed 30 s later) with a message naming WHAT, so that nothing can hang.
# The banner says how long the script has run (bash's SECONDS), so that a log shows
# where the time went.
step() { printf '\n==> [%dm%02ds] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }

bounded() {
    local limit=$1 what=$2
    shift 2
    local rc=0
    timeout --kill-after=30 "$limit" "$@" || rc=$?
    if [ "$rc" = 124 ] || [ "$rc" = 137 ]; then
        echo "error: $what did not finish within $((limit / 60)) min and was stopped (a stalled download, build or process?)" >&2
        exit 1
    fi
    return "$rc"
}
