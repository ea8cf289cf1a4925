#!/bin/sh
# The seed corpus: every model under models/ copied into corpus/<target>/ (not committed;
# libFuzzer adds what it finds there). Run from anywhere.
set -e
here=$(cd "$(dirname "$0")" && pwd)
for target in pipeline tokens; do
    mkdir -p "$here/corpus/$target"
    find "$here/../models" -name '*.vib' | while read -r f; do
        cp "$f" "$here/corpus/$target/$(echo "${f#"$here/../models/"}" | tr / _)"
    done
done
echo "seeded $(ls "$here/corpus/tokens" | wc -l) files per target"
