#!/usr/bin/env node
// Structural check of deploy/compose.yaml (no Docker Compose on this machine, and Debian's
// podman-compose 1.0.3 has no `config` and ignores depends_on conditions): the YAML parses (with
// merge keys, as Compose reads it), a one-shot `build` service of the builder target writes the
// shared volume, `server` waits for it to complete successfully and mounts it read-only, and the
// stop grace period covers the server's shutdown deadline.
'use strict';
const fs = require('fs');
const path = require('path');
const YAML = require(path.join(__dirname, '..', 'node_modules', 'yaml'));
const file = process.argv[2] || path.join(__dirname, '..', 'compose.yaml');
let failures = 0;
const check = (cond, msg) => { console.log(`${cond ? 'ok' : 'FAIL'}: ${msg}`); if (!cond) failures++; };

const doc = YAML.parseDocument(fs.readFileSync(file, 'utf8'), { merge: true, uniqueKeys: true });
check(doc.errors.length === 0, `YAML parses${doc.errors.length ? ': ' + doc.errors[0].message : ''}`);
const c = doc.toJS({ maxAliasCount: 50 }) || {};
const known = new Set(['name', 'services', 'volumes', 'networks', 'configs', 'secrets']);
for (const k of Object.keys(c)) check(known.has(k) || k.startsWith('x-'), `top-level key ${k} is Compose's`);
const s = c.services || {};
const build = s.build || {}, server = s.server || {};
check(build.build && build.build.target === 'builder', 'build: the Dockerfile\'s builder stage');
check(build.build && build.build.dockerfile === 'deploy/Dockerfile' && build.build.context === '..', 'build: context is the repository root');
check(server.build && !server.build.target, 'server: the Dockerfile\'s final stage');
check(build.restart === 'no', 'build: one-shot (restart "no")');
check(server.depends_on && server.depends_on.build && server.depends_on.build.condition === 'service_completed_successfully',
      'server: depends_on build with condition service_completed_successfully');
const vol = (svc) => (svc.volumes || []).map((v) => (typeof v === 'string' ? v : `${v.source}:${v.target}${v.read_only ? ':ro' : ''}`));
check(vol(build).includes('data:/data'), 'build: writes the named volume at /data');
check(vol(server).includes('data:/data:ro'), 'server: mounts the same volume read-only');
check(c.volumes && 'data' in c.volumes, 'the volume is declared');
const env = server.environment || {};
check(env.LODGLOBE_DATA === '/data' && /^0\.0\.0\.0:\d+$/.test(env.LODGLOBE_LISTEN || ''), 'server: serves /data on all interfaces');
const port = (env.LODGLOBE_LISTEN || '').split(':')[1];
check((server.ports || []).some((p) => String(p).endsWith(`:${port}`)), 'server: publishes the listen port');
const grace = parseInt(server.stop_grace_period || '10', 10);
check(grace > Number(env.LODGLOBE_SHUTDOWN_TIMEOUT || 5), `server: stop_grace_period ${grace} s > shutdown deadline`);
check(server.read_only === true, 'server: read-only root file system');
const script = [].concat(build.command || []).join('\n');
check(/lodglobe build/.test(script) && /mv /.test(script), 'build: builds under a temporary name and renames');
console.log(`compose: ${failures} failures`);
process.exit(failures ? 1 : 0);
