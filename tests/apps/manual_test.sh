#!/usr/bin/env bash
# dsm's man page and bash completion, as built (usage: manual_test.sh DSM APPS_BUILD_DIR): the
# page renders with man -l and documents every command and option --help lists; the completion
# completes commands, a command's options and help's commands.
set -euo pipefail
dsm=$1
dir=$2
fail() { echo "manual_test: $*" >&2; exit 1; }
command -v man > /dev/null || { echo "manual_test: no man here (Debian: man-db): skipped"; exit 77; }

page=$(MANWIDTH=120 LC_ALL=C man -l "$dir/dsm.1" 2>&1) || fail "man -l $dir/dsm.1 failed: $page"
commands=$("$dsm" --help | sed -n '/^Subcommands:/,$p' | awk 'NR > 1 && NF {print $1}')
[ -n "$commands" ] || fail "no commands in dsm --help"
for c in $commands; do
    grep -qx "   $c" <<< "$page" || fail "the man page has no section for $c"
    # The command's own section: from its heading to the next one.
    section=$(awk -v c="   $c" '$0 == c {on = 1; next} on && /^   [a-z]+$/ {exit} on' <<< "$page")
    for option in $("$dsm" help "$c" | grep -o -- '--[a-z][a-z-]*' | sort -u); do
        grep -qE -- "${option}([^a-z-]|\$)" <<< "$section" || fail "the man page does not document $c's $option"
    done
done
grep -q -- "--max-error FLOAT" <<< "$page" || fail "the man page does not give --max-error's value"

complete_words() { # the completions of the words given, the last one being completed
    bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _dsm; printf "%s\n" "${COMPREPLY[@]}"' \
        _ "$dir/dsm.bash" "$@" | sort | tr '\n' ' '
}
[ "$(complete_words dsm ba)" = "bake " ] || fail "dsm ba completes to '$(complete_words dsm ba)'"
[ "$(complete_words dsm bake --s)" = "--samples --seed --step " ] ||
    fail "dsm bake --s completes to '$(complete_words dsm bake --s)'"
[ "$(complete_words dsm help ex)" = "example export " ] || fail "dsm help ex completes to '$(complete_words dsm help ex)'"
echo "manual_test: the man page documents $(wc -w <<< "$commands") commands; completion works"
