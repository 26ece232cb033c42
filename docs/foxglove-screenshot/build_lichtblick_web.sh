#!/usr/bin/env bash
# How the Lichtblick web dist that made pqs-three-boxes.png was built (offline but for the npm registry).
# Usage: build_lichtblick_web.sh LICHTBLICK_SRC_DIR      -> dist in LICHTBLICK_SRC_DIR/web/.webpack
# Built from lichtblick-suite/lichtblick 66adecb99ca4363b1028c750919c9046609f5c85 (v1.28.1 in package.json).
# Local deviations from upstream (all inside the throwaway source tree):
#  * the npm registry reachable here lacks 5 pinned versions, so package.json "resolutions" pin the
#    versions it has: @lichtblick/tsconfig 1.1.2->1.0.0, @lichtblick/eslint-plugin 2.0.7->1.0.4,
#    @lichtblick/rosbag2 1.0.7->1.0.0, @lichtblick/rosbag2-web 1.0.5->1.0.0, flatbuffers_reflection 1.3.0->0.0.7
#    (so ROS 2 .db3 bags and flatbuffer schemas may not work in this build; MCAP with ROS 2 msgs does);
#  * @lichtblick/tsconfig 1.0.0 uses moduleResolution "node", an error under TypeScript 6:
#    "ignoreDeprecations": "6.0" is added to node_modules/@lichtblick/tsconfig/base.json;
#  * install scripts disabled (YARN_ENABLE_SCRIPTS=false; no electron/playwright binaries);
#  * web/webpack.fast.ts = web/webpack.config.ts (main config only) without source maps and
#    without ForkTsCheckerWebpackPlugin (no type check).
set -euo pipefail
cd "${1:?usage: build_lichtblick_web.sh LICHTBLICK_SRC_DIR}"
export COREPACK_ENABLE_DOWNLOAD_PROMPT=0 COREPACK_NPM_REGISTRY=https://registry.npmjs.org   # yarn 4 from npm
export YARN_NPM_REGISTRY_SERVER=https://registry.npmjs.org
export ELECTRON_SKIP_BINARY_DOWNLOAD=1 PUPPETEER_SKIP_DOWNLOAD=1 PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 HUSKY=0
export YARN_ENABLE_SCRIPTS=false YARN_ENABLE_TELEMETRY=0
corepack enable
python3 - <<'PY'
import json, collections
p = json.load(open("package.json"), object_pairs_hook=collections.OrderedDict)
p["resolutions"].update({"@lichtblick/tsconfig": "1.0.0", "@lichtblick/eslint-plugin": "1.0.4",
    "@lichtblick/rosbag2-web": "1.0.0", "@lichtblick/rosbag2": "1.0.0", "flatbuffers_reflection": "0.0.7"})
json.dump(p, open("package.json", "w"), indent=2); open("package.json", "a").write("\n")
PY
nice -n 19 yarn install
grep -q ignoreDeprecations node_modules/@lichtblick/tsconfig/base.json ||
  sed -i 's/"moduleResolution": "node",/"moduleResolution": "node",\n    "ignoreDeprecations": "6.0",/' node_modules/@lichtblick/tsconfig/base.json
cat > web/webpack.fast.ts <<'TS'
// Local build helper (not upstream): production web build without source maps and without type checking.
import path from "path";
import { ConfigParams, mainConfig } from "@lichtblick/suite-web/src/webpackConfigs";
import packageJson from "../package.json";

const params: ConfigParams = {
  outputPath: path.resolve(__dirname, ".webpack"),
  contextPath: path.resolve(__dirname, "src"),
  entrypoint: "./entrypoint.tsx",
  prodSourceMap: false,
  version: packageJson.version,
};
export default (env: unknown, argv: any) => {
  const cfg: any = mainConfig(params)(env, argv);
  cfg.plugins = (cfg.plugins ?? []).filter((p: any) => p?.constructor?.name !== "ForkTsCheckerWebpackPlugin");
  cfg.devtool = false;
  return cfg;
};
TS
nice -n 19 yarn webpack --mode production --config web/webpack.fast.ts
echo "dist: $PWD/web/.webpack"
