#!/bin/sh
# REPL tests on a real pty (expect): prompts, multi-line, printing, errors,
# Ctrl-C during a loop and at the prompt, Tab completion, help, history.
. tests/cli/setup.sh
expect tests/cli/repl.exp "$FD" "$TMP/history" > "$OUT" 2>&1
ended=no
while IFS= read -r line; do
  case $line in
    END) ended=yes ;;
    ok\ *) ok ;;
    FAIL*) bad "$line" ;;
    *) echo "$line" >&2 ;;
  esac
done < "$OUT"
# a Tcl error stops the script early: its checks must not vanish silently
[ "$ended" = yes ] || bad "repl.exp stopped before its end (see the messages above)"
finish repl
