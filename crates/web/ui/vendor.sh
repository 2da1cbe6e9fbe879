#!/bin/sh
# Copy uPlot from node_modules (after `npm ci`) into the assets the binary
# embeds. The browser tests check the copy equals node_modules'.
set -eu
cd "$(dirname "$0")"
dist=node_modules/uplot/dist
cp "$dist/uPlot.iife.min.js" "$dist/uPlot.min.css" ../assets/vendor/
cp node_modules/uplot/LICENSE ../assets/vendor/uPlot.LICENSE
echo "vendored uPlot $(node -p "require('./node_modules/uplot/package.json').version")"
