#!/bin/bash
# SPDX-License-Identifier: MIT
# The bash completion (completion/omnisim) as bash-completion runs it: the
# subcommands, their options, option values, scenario keys after --set and
# --vary, and files.
# usage: completion-test.sh OMNISIM ROOT
set -u
cli=$1
root=$2
framework=/usr/share/bash-completion/bash_completion
[ -r "$framework" ] || { echo "SKIP: bash-completion is not installed ($framework)"; exit 77; }
# shellcheck disable=SC1090
source "$framework"
# shellcheck disable=SC1091
source "$root/completion/omnisim"
export PATH="$(dirname "$cli"):$PATH"
cd "$root" || exit 1
failed=0

# The completions of the last word of the line given.
complete_line() {
    COMP_WORDS=("$@")
    COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
    COMP_LINE="$*"
    COMP_POINT=${#COMP_LINE}
    COMPREPLY=()
    _omnisim omnisim "${COMP_WORDS[COMP_CWORD]}" "${COMP_WORDS[COMP_CWORD - 1]}"
    printf '%s\n' "${COMPREPLY[@]}"
}

expect() { # expect WANTED WORDS...: WANTED is among the completions of WORDS
    local wanted=$1
    shift
    if complete_line "$@" | grep -qxF -- "$wanted"; then
        echo "PASS: '$*' offers $wanted"
    else
        echo "FAIL: '$*' does not offer $wanted; it offers: $(complete_line "$@" | tr '\n' ' ')"
        failed=1
    fi
}

expect serve omnisim se
expect sweep omnisim ""
expect --version omnisim --v
expect --no-plots omnisim run scenarios/paper_fig5.ini --no
expect --clock omnisim serve scenarios/paper_fig5.ini --cl
expect lockstep omnisim serve scenarios/paper_fig5.ini --clock ""
expect cia402 omnisim serve scenarios/paper_fig5.ini --profile c
expect --eds omnisim serve --e
expect lhs omnisim sweep scenarios/paper_fig5.ini --sample l
expect --objective omnisim sweep scenarios/paper_fig5.ini --obj
expect controller.kp= omnisim run scenarios/paper_fig5.ini --set controller.k
expect wheel.2.normal= omnisim sweep scenarios/four_wheels.ini --vary wheel.2.no
expect wheel.4.normal= omnisim sweep scenarios/four_wheels.ini --vary wheel.4.no
expect friction.knee= omnisim check scenarios/paper_fig5.ini --set fri
expect scenarios/paper_fig5.ini omnisim run scenarios/paper_f
expect run omnisim help r
expect fit omnisim fi
expect view omnisim vi
expect --max-viewers omnisim serve scenarios/paper_fig5.ini --max-v
expect --starts omnisim fit scenarios/carpet_drive.ini --sta
expect motor.resistance= omnisim fit scenarios/carpet_drive.ini --free motor.resis
exit $failed
