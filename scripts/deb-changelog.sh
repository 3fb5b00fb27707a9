#!/bin/sh
# SPDX-License-Identifier: MIT
# debian/changelog for VERSION, from CHANGELOG.md: its first heading must be
# "## VERSION (YYYY-MM-DD)" (the version is defined once, in omnisim.h); an
# "## Unreleased" heading above it, what the next version will bring, is
# passed over.
# usage: deb-changelog.sh VERSION CHANGELOG.md
set -eu
version=$1
changelog=$2
heading=$(grep '^## ' "$changelog" | grep -v -m1 '^## Unreleased$' || true)
case $heading in
    "## $version ("*")") ;;
    *) echo "deb-changelog: the first version heading of $changelog is '$heading', not '## $version (DATE)'" >&2
       exit 1 ;;
esac
date=$(printf '%s\n' "$heading" | sed 's/.*(\(.*\))/\1/')
printf 'omnisim (%s) unstable; urgency=medium\n\n' "$version"
printf '  * Release %s; CHANGELOG.md says what it brought.\n\n' "$version"
printf ' -- The omnisim developers <omnisim@packages.invalid>  %s\n' \
    "$(LC_ALL=C date -u -d "$date 12:00:00" '+%a, %d %b %Y %H:%M:%S +0000')"
