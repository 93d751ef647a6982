// The Khronos glTF-Validator (npm gltf-validator) on one .glb: prints its JSON report.
// Usage: node tests/js/validate_gltf.cjs FILE.glb   (exit 0; the test reads the counts)
const fs = require("fs");
const validator = require("gltf-validator");

const file = process.argv[2];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 100 })
  .then((report) => {
    process.stdout.write(JSON.stringify(report));
  })
  .catch((err) => {
    process.stderr.write(`validator failed: ${err}\n`);
    process.exit(1);
  });
