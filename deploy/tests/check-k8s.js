#!/usr/bin/env node
// Offline checks of rendered Kubernetes manifests (`kubectl kustomize DIR | node check-k8s.js`):
//  1. every object is loaded into its kubernetes-models class (pinned in deploy/package-lock.json)
//     and validate()d against the Kubernetes OpenAPI schema of that class;
//  2. the properties deploy/README.md promises are asserted (probes, security, replicas, grace period,
//     the Indexed Job's one index per data set, ReadWriteMany, the WebSocket ingress timeouts).
// Prints one line per object and per failed property; exit 1 on any failure.
'use strict';
const fs = require('fs');
const path = require('path');
const YAML = require(path.join(__dirname, '..', 'node_modules', 'yaml'));
const models = path.join(__dirname, '..', 'node_modules', 'kubernetes-models');

const docs = YAML.parseAllDocuments(fs.readFileSync(process.argv[2] || 0, 'utf8'));
let failures = 0;
const fail = (msg) => { console.log(`FAIL: ${msg}`); failures++; };
const check = (cond, msg) => { if (!cond) fail(msg); };

const objects = [];
for (const d of docs) {
  if (d.errors.length) { fail(`YAML: ${d.errors[0].message}`); continue; }
  const o = d.toJS();
  if (o) objects.push(o);
}

// 1. Schema validation: apiVersion "apps/v1" -> kubernetes-models/apps/v1, "v1" -> kubernetes-models/v1.
for (const o of objects) {
  const name = `${o.kind}/${o.metadata && o.metadata.name}`;
  let Cls;
  try {
    Cls = require(path.join(models, o.apiVersion))[o.kind];
  } catch (e) { /* handled below */ }
  if (!Cls) { fail(`${name}: no model for ${o.apiVersion} ${o.kind}`); continue; }
  try {
    new Cls(o).validate();
    console.log(`valid: ${o.apiVersion} ${name}`);
  } catch (e) {
    fail(`${name}: ${e.message}${e.errors ? ' ' + JSON.stringify(e.errors).slice(0, 800) : ''}`);
  }
}

// 2. What the deployment promises.
const one = (kind) => {
  const found = objects.filter((o) => o.kind === kind);
  check(found.length === 1, `exactly one ${kind} (found ${found.length})`);
  return found[0] || {};
};
const dep = one('Deployment');
const job = one('Job');
const hpa = one('HorizontalPodAutoscaler');
const pdb = one('PodDisruptionBudget');
const pvc = one('PersistentVolumeClaim');
const ing = one('Ingress');
const svc = one('Service');
const cm = one('ConfigMap');
const get = (o, p) => p.split('.').reduce((x, k) => (x == null ? undefined : x[k]), o);
const envOf = (c) => Object.fromEntries((c.env || []).map((e) => [e.name, e.value]));

const pod = get(dep, 'spec.template.spec') || {};
const server = (pod.containers || [])[0] || {};
check(get(dep, 'spec.replicas') >= 2, 'Deployment: at least 2 replicas');
check(get(server, 'readinessProbe.httpGet.path') === '/readyz', 'Deployment: readiness on /readyz');
check(get(server, 'livenessProbe.httpGet.path') === '/healthz', 'Deployment: liveness on /healthz');
for (const c of [...(pod.initContainers || []), ...(pod.containers || [])]) {
  check(get(c, 'resources.requests.cpu') && get(c, 'resources.requests.memory'), `${c.name}: resource requests`);
  check(get(c, 'resources.limits.cpu') && get(c, 'resources.limits.memory'), `${c.name}: resource limits`);
  check(get(c, 'securityContext.readOnlyRootFilesystem') === true, `${c.name}: readOnlyRootFilesystem`);
  check(get(c, 'securityContext.allowPrivilegeEscalation') === false, `${c.name}: no privilege escalation`);
}
check(get(pod, 'securityContext.runAsNonRoot') === true, 'Deployment: runAsNonRoot');
// Grace period: preStop sleep + the server's shutdown deadline + a margin.
const env = envOf(server);
const deadline = Number(env.LODGLOBE_SHUTDOWN_TIMEOUT || 5);
const preStop = (get(server, 'lifecycle.preStop.exec.command') || []);
const sleep = preStop[0] && preStop[0].endsWith('sleep') ? Number(preStop[1]) : 0;
const grace = get(pod, 'terminationGracePeriodSeconds');
check(grace >= sleep + deadline + 2, `Deployment: terminationGracePeriodSeconds ${grace} >= preStop ${sleep} + deadline ${deadline} + margin`);
check(env.LODGLOBE_LISTEN && env.LODGLOBE_LISTEN.startsWith('0.0.0.0:'), 'Deployment: listens on all interfaces');
check((pod.volumes || []).some((v) => get(v, 'persistentVolumeClaim.readOnly') === true), 'Deployment: data volume read-only');
check(!get(svc, 'spec.sessionAffinity') || get(svc, 'spec.sessionAffinity') === 'None', 'Service: no sticky sessions');

check(get(hpa, 'apiVersion') === 'autoscaling/v2', 'HPA: autoscaling/v2');
check(get(hpa, 'spec.scaleTargetRef.name') === get(dep, 'metadata.name'), 'HPA: targets the Deployment');
check(get(hpa, 'spec.minReplicas') >= 2, 'HPA: at least 2 replicas');
const sel = JSON.stringify(get(pdb, 'spec.selector.matchLabels'));
check(sel === JSON.stringify(get(dep, 'spec.selector.matchLabels')), 'PDB: selects the Deployment\'s pods');

const lines = (get(cm, 'data') || {})['datasets.txt'] || '';
const datasets = lines.split('\n').filter((l) => l.trim());
check(get(job, 'spec.completionMode') === 'Indexed', 'Job: completionMode Indexed');
check(get(job, 'spec.completions') === datasets.length, `Job: completions ${get(job, 'spec.completions')} = data sets ${datasets.length}`);
check((get(pvc, 'spec.accessModes') || []).includes('ReadWriteMany'), 'PVC: ReadWriteMany');
const claim = get(pvc, 'metadata.name');
check((get(job, 'spec.template.spec.volumes') || []).some((v) => get(v, 'persistentVolumeClaim.claimName') === claim), 'Job: writes the shared claim');
check((pod.volumes || []).some((v) => get(v, 'persistentVolumeClaim.claimName') === claim), 'Deployment: reads the shared claim');

const ann = get(ing, 'metadata.annotations') || {};
check(Number(ann['nginx.ingress.kubernetes.io/proxy-read-timeout']) >= 600, 'Ingress: long proxy-read-timeout');
check(Number(ann['nginx.ingress.kubernetes.io/proxy-send-timeout']) >= 600, 'Ingress: long proxy-send-timeout');
check(get(ing, 'spec.rules.0.http.paths.0.backend.service.name') === get(svc, 'metadata.name'), 'Ingress: routes to the Service');

// An overlay names real images; the base leaves the bare names for overlays to replace.
if (process.env.EXPECT_IMAGE_PREFIX) {
  for (const o of [dep, job]) {
    const spec = get(o, 'spec.template.spec') || {};
    for (const c of [...(spec.initContainers || []), ...(spec.containers || [])]) {
      check(c.image.startsWith(process.env.EXPECT_IMAGE_PREFIX) && /:[^/]+$/.test(c.image), `${c.name}: image ${c.image} from the overlay, tagged`);
    }
  }
}
console.log(`k8s: ${objects.length} objects, ${failures} failures`);
process.exit(failures ? 1 : 0);
