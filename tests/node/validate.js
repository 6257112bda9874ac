// Validate glTF files with the Khronos glTF-Validator; print one JSON report per file.
// usage: node validate.js FILE.glb [...]   (the .glb's external images resolve beside it)
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  return { file, issues: report.issues, info: report.info };
}

(async () => {
  const out = [];
  for (const file of process.argv.slice(2)) out.push(await validate(file));
  process.stdout.write(JSON.stringify(out));
})().catch((e) => { console.error(String(e)); process.exit(1); });
