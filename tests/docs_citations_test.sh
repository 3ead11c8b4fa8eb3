#!/usr/bin/env bash
# Every citation of a document resolves inside the repository: no file names a document the
# repo lacks (notes kept elsewhere), and every "docs/<name>.md §N" names a section that
# docs/<name>.md has (a heading "## N." or "### N").
#   docs_citations_test.sh SOURCE_DIR
set -uo pipefail
cd "$1" || exit 1
fail=0
files=$(git ls-files 2>/dev/null || find . -type f -not -path './build/*' -not -path './.git/*')
outside=$(grep -nE 'REFERENCE\.md|DESIGN\.md|FIDELITY_AUDIT|STYLE\.md|\.\./shared/' $files 2>/dev/null |
  grep -v '^tests/docs_citations_test.sh:')
if [[ -n $outside ]]; then
  echo "FAIL (docs): these lines cite documents that are not in the repository:"
  echo "$outside" | head -20
  fail=1
fi
# docs/<name>.md §N[.M][, §N...]: every section named must exist
while IFS= read -r hit; do
  doc=${hit%% *}
  section=${hit#* }
  [[ -f $doc ]] || { echo "FAIL (docs): cites $doc, which does not exist"; fail=1; continue; }
  grep -qE "^#+ ${section//./\\.}([. ]|$)" "$doc" ||
    { echo "FAIL (docs): cites $doc §$section, which has no such section"; fail=1; }
done < <(grep -ohE 'docs/[a-z_]+\.md §[0-9]+(\.[0-9]+)?' $files 2>/dev/null | sed 's/ §/ /' | sort -u)
((fail)) || echo "PASS (docs): every cited document and section is in the repository"
exit $fail
