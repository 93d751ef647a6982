// The viewer's player (src/mgpipe/viz/viewer/player.js): a browser script, not a module, run
// after plotly.js in the page mgpipe.viz.viewer writes. `npx eslint src/mgpipe/viz/viewer`.
import js from "@eslint/js";

export default [
  { ignores: [".venv/**", "results/**", "build/**", "node_modules/**"] },
  js.configs.recommended,
  {
    files: ["src/mgpipe/viz/viewer/*.js"],
    languageOptions: {
      ecmaVersion: 2020,
      sourceType: "script",
      globals: {
        Plotly: "readonly",
        document: "readonly",
        window: "readonly",
        performance: "readonly",
        requestAnimationFrame: "readonly",
      },
    },
  },
  {
    // the live steering page (src/mgpipe/viz/live/live.js, mgpipe serve): also polls its server
    files: ["src/mgpipe/viz/live/*.js"],
    languageOptions: {
      ecmaVersion: 2020,
      sourceType: "script",
      globals: {
        Plotly: "readonly",
        document: "readonly",
        window: "readonly",
        location: "readonly",
        fetch: "readonly",
        setTimeout: "readonly",
        URLSearchParams: "readonly",
        requestAnimationFrame: "readonly",
      },
    },
  },
];
