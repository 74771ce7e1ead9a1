// The viewer: sends the chosen file to /segment (the same route every client uses) and draws the
// answer with three.js, vendored by scripts/vendor_three.sh and served by the service itself.
import * as THREE from '/static/vendor/three/three.module.min.js';
import { OrbitControls } from '/static/vendor/three/OrbitControls.js';

const GRASPABLE = new THREE.Color(0xe0242a);
const OTHER = new THREE.Color(0xf2c21b);
const $ = (id) => document.getElementById(id);

const holder = $('canvas-holder');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setClearColor(0xffffff);
holder.appendChild(renderer.domElement);
renderer.domElement.setAttribute('aria-label', 'segmented point cloud: drag to orbit, scroll to zoom');
renderer.domElement.setAttribute('role', 'img');
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(45, 1, 0.001, 1000);
camera.up.set(0, 0, 1);
camera.position.set(1, -1.5, 1);
const controls = new OrbitControls(camera, renderer.domElement);
// arrow keys pan when the canvas has focus (tab to it), never while a form control has it
renderer.domElement.tabIndex = 0;
controls.listenToKeyEvents(renderer.domElement);
let cloud = null;
let answer = null;
const regionMarks = new THREE.Group();  // each grasp region's principal axes and approach arrow
scene.add(regionMarks);

function resize() {
  const { clientWidth: w, clientHeight: h } = holder;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(holder);
resize();
renderer.setAnimationLoop(() => { controls.update(); renderer.render(scene, camera); });

function status(text, isError = false) {
  $('status').textContent = text;
  $('status').classList.toggle('error', isError);
}

function colours(a, mode) {
  const out = new Float32Array(a.labels.length * 3);
  const c = new THREE.Color();
  for (let i = 0; i < a.labels.length; i++) {
    if (mode === 'probability') c.copy(OTHER).lerp(GRASPABLE, a.graspable_probability[i]);
    else c.copy(a.labels[i] ? GRASPABLE : OTHER);
    c.toArray(out, 3 * i);
  }
  return out;
}

function draw(a) {
  if (cloud) { scene.remove(cloud); cloud.geometry.dispose(); cloud.material.dispose(); }
  const positions = new Float32Array(a.points.flat());
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  geometry.setAttribute('color', new THREE.BufferAttribute(colours(a, $('colour').value), 3));
  geometry.computeBoundingSphere();
  const { center, radius } = geometry.boundingSphere;
  const material = new THREE.PointsMaterial({ vertexColors: true, sizeAttenuation: false, size: Number($('size').value) });
  cloud = new THREE.Points(geometry, material);
  scene.add(cloud);
  // the whole object in view, from above and to the side, whatever its units
  controls.target.copy(center);
  camera.near = radius / 100; camera.far = radius * 100;
  camera.position.copy(center).add(new THREE.Vector3(1.2, -1.8, 1.3).multiplyScalar(radius * 1.4));
  camera.updateProjectionMatrix();
  controls.update();
}

function drawRegions(a) {
  regionMarks.clear();
  for (const r of a.grasp_regions ?? []) {
    const centre = new THREE.Vector3(...r.centroid);
    const size = Math.max(...r.extents);
    const approach = new THREE.Vector3(...r.approach);
    // the way in: an arrow from outside that ends on the grasp point
    const start = new THREE.Vector3(...r.grasp_point).addScaledVector(approach, size);
    regionMarks.add(new THREE.ArrowHelper(approach.clone().negate(), start, size, 0x1f5fbf, size / 4, size / 8));
    r.axes.forEach((axis, i) => {
      const half = new THREE.Vector3(...axis).multiplyScalar(Math.max(r.extents[i], size / 20) / 2);
      const line = new THREE.BufferGeometry().setFromPoints([centre.clone().sub(half), centre.clone().add(half)]);
      regionMarks.add(new THREE.Line(line, new THREE.LineBasicMaterial({ color: 0x111111 })));
    });
  }
}

function showResult(a) {
  const pct = (x) => `${(100 * x).toFixed(2)} %`;
  $('r-points').textContent = String(a.num_points);
  $('r-fraction').textContent = pct(a.graspable_fraction);
  $('r-iou').textContent = a.iou ? `${pct(a.iou.mean)} (graspable ${pct(a.iou.graspable)}, rest ${pct(a.iou.non_graspable)})` : 'no labels sent';
  $('r-up').textContent = `${a.orientation}: [${a.up.join(', ')}]`;
  $('r-timings').textContent = Object.entries(a.timings_ms).map(([k, v]) => `${k} ${v}`).join(', ');
  $('r-model').textContent = `${a.model.name} ${a.model.version}, sha256 ${a.model.sha256}`;
  $('r-warnings').textContent = a.warnings.length ? a.warnings.join('; ') : 'none';
  $('r-regions').textContent = a.grasp_regions.length
    ? a.grasp_regions.map((r) => `${r.point_count} points, p ${r.mean_probability}`).join('; ')
    : 'none';
  $('result').hidden = false;
}

async function detailOf(response) {
  try {
    const body = await response.json();
    if (typeof body.detail === 'string') return body.detail;
    return JSON.stringify(body.detail ?? body);
  } catch { return `${response.status} ${response.statusText}`; }
}

async function segment(event) {
  event.preventDefault();
  const file = $('file').files[0];
  if (!file) { status('Choose a point-cloud file first.', true); return; }
  const form = new FormData();
  form.append('file', file, file.name);
  form.append('class_id', $('class').value);
  if ($('labels').files[0]) form.append('labels', $('labels').files[0], $('labels').files[0].name);
  if ($('any').checked) form.append('orientation', 'any');
  form.append('views', $('views').value || '1');
  const headers = {};
  if ($('apikey').value) headers['X-API-Key'] = $('apikey').value;
  $('submit').disabled = true;
  status(`Segmenting ${file.name} …`);
  try {
    const response = await fetch('/segment?include_points=true', { method: 'POST', body: form, headers });
    if (!response.ok) { status(`Error ${response.status}: ${await detailOf(response)}`, true); return; }
    answer = await response.json();
    draw(answer);
    drawRegions(answer);
    showResult(answer);
    const n = answer.labels.reduce((s, x) => s + x, 0);
    status(`${file.name}: ${n} of ${answer.num_points} points graspable${answer.iou ? `, IoU ${(100 * answer.iou.mean).toFixed(2)} %` : ''}.`);
  } catch (error) {
    status(`The service did not answer: ${error.message}`, true);
  } finally {
    $('submit').disabled = false;
  }
}

async function loadClasses() {
  try {
    const response = await fetch('/classes');
    if (!response.ok) throw new Error(await detailOf(response));
    for (const c of await response.json()) {
      const option = document.createElement('option');
      option.value = c.name;
      option.textContent = `${c.name} (graspable: ${c.graspable})`;
      $('class').appendChild(option);
    }
  } catch (error) {
    status(`Could not load the classes: ${error.message}`, true);
  }
}

const drop = $('drop');
drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  if (e.dataTransfer.files.length) { $('file').files = e.dataTransfer.files; status(`${e.dataTransfer.files[0].name} ready: Segment.`); }
});
$('controls').addEventListener('submit', segment);
$('colour').addEventListener('change', () => { if (answer && cloud) cloud.geometry.getAttribute('color').copyArray(colours(answer, $('colour').value)).needsUpdate = true; });
$('size').addEventListener('input', () => { if (cloud) cloud.material.size = Number($('size').value); });
loadClasses();
