// Runs the Khronos glTF validator (npm gltf-validator, pinned in package-lock.json) on glb files and
// prints every issue. Exit status 1 when any file has an error, or, with --strict, a warning.
// Usage: node validate-gltf.js [--strict] FILE...
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

const severities = ['Error', 'Warning', 'Information', 'Hint'];

async function main(argv) {
  const strict = argv[0] === '--strict';
  const files = strict ? argv.slice(1) : argv;
  if (files.length === 0) throw new Error('usage: node validate-gltf.js [--strict] FILE...');
  let failed = false;
  for (const file of files) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      uri: path.basename(file),
      maxIssues: 0,          // report everything
      writeTimestamp: false,
    });
    const i = report.issues;
    const info = report.info || {};
    console.log(`${path.basename(file)}: validator ${report.validatorVersion}: ${i.numErrors} errors, ` +
                `${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints; ` +
                `generator ${info.generator}, ${info.drawCallCount} draw call(s), ` +
                `${info.totalVertexCount} vertices, ${info.totalTriangleCount} triangles` +
                (info.extensionsRequired ? `, requires ${info.extensionsRequired.join(' ')}` : ''));
    for (const m of i.messages) console.log(`  ${severities[m.severity] || m.severity} ${m.code} at ${m.pointer || '/'}: ${m.message}`);
    if (i.numErrors > 0 || (strict && i.numWarnings > 0)) failed = true;
  }
  return failed ? 1 : 0;
}

main(process.argv.slice(2)).then((code) => process.exit(code), (err) => {
  console.error(`validate-gltf: ${err}`);
  process.exit(1);
});
