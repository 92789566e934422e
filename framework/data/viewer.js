// The interact2ar viewer: every panel is one motion (joint positions from the toolkit), drawn as
// spheres and capsules per person in a lit scene with a floor, all panels on one clock.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('viewer-data').textContent);
const JOINTS = data.parents.length;

function floats(base64) {
  const bytes = Uint8Array.from(atob(base64), c => c.charCodeAt(0));
  return new Float32Array(bytes.buffer);
}

const colorOf = p => new THREE.Color(...data.colors[p % data.colors.length]);
const css = c => `rgb(${c.map(v => Math.round(v * 255)).join(',')})`;

// One person: an instanced sphere per joint and an instanced capsule-like cylinder per bone.
class Figure {
  constructor(scene, person) {
    const material = new THREE.MeshStandardMaterial({ color: colorOf(person), roughness: 0.6 });
    this.joints = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 14, 10), material, JOINTS);
    this.bones = new THREE.InstancedMesh(new THREE.CylinderGeometry(1, 1, 1, 12), material, JOINTS);
    for (const mesh of [this.joints, this.bones]) {
      mesh.castShadow = true;
      mesh.frustumCulled = false;
      scene.add(mesh);
    }
  }

  pose(positions, offset) {
    const m = new THREE.Matrix4(), q = new THREE.Quaternion(), s = new THREE.Vector3();
    const at = j => new THREE.Vector3(positions[offset + 3 * j], positions[offset + 3 * j + 1], positions[offset + 3 * j + 2]);
    const up = new THREE.Vector3(0, 1, 0);
    for (let j = 0; j < JOINTS; ++j) {
      const r = data.joint_radius_m[j];
      m.compose(at(j), q.identity(), s.set(r, r, r));
      this.joints.setMatrixAt(j, m);
      const parent = data.parents[j], b = data.bone_radius_m[j];
      if (parent < 0 || b <= 0) {
        m.makeScale(0, 0, 0);
      } else {
        const a = at(parent), d = at(j).sub(a), length = d.length();
        q.setFromUnitVectors(up, length > 1e-9 ? d.clone().divideScalar(length) : up);
        m.compose(a.addScaledVector(d, 0.5), q, s.set(b, length, b));
      }
      this.bones.setMatrixAt(j, m);
    }
    this.joints.instanceMatrix.needsUpdate = true;
    this.bones.instanceMatrix.needsUpdate = true;
  }
}

// The extent of a motion over every frame: centre and size, for the camera, floor and shadows.
function bounds(positions) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < positions.length; i += 3) {
    for (let k = 0; k < 3; ++k) {
      lo[k] = Math.min(lo[k], positions[i + k]);
      hi[k] = Math.max(hi[k], positions[i + k]);
    }
  }
  const centre = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  return { centre, size: Math.max(hi[0] - lo[0], hi[2] - lo[2], hi[1] - lo[1], 1) };
}

class Panel {
  constructor(spec, index, container) {
    this.spec = spec;
    this.positions = floats(spec.positions);
    this.closest = spec.closest_m ? floats(spec.closest_m) : null;
    this.frames = spec.frames;
    this.element = document.createElement('div');
    this.element.className = 'panel';
    this.element.innerHTML = `<h2></h2><div class="view"><div class="legend"></div></div><div class="segment"></div>
      <canvas class="timeline"></canvas>${this.closest ? '<canvas class="closest"></canvas>' : ''}`;
    this.element.querySelector('h2').textContent = spec.title;
    this.element.querySelector('.legend').innerHTML = Array.from({ length: spec.persons },
      (_, p) => `<span style="background:${css(data.colors[p % data.colors.length])}"></span>P${p + 1}`).join('');
    container.appendChild(this.element);
    this.view = this.element.querySelector('.view');
    this.segmentLine = this.element.querySelector('.segment');
    this.timeline = this.element.querySelector('canvas.timeline');
    this.plot = this.element.querySelector('canvas.closest');

    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFSoftShadowMap;
    this.view.prepend(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xeef0f3);
    const { centre, size } = bounds(this.positions);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8d8d, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 2.2);
    sun.position.set(centre.x + size, 4 + size, centre.z + size);
    sun.target.position.set(centre.x, 0, centre.z);
    sun.castShadow = true;
    sun.shadow.mapSize.set(2048, 2048);
    const reach = size + 1;
    Object.assign(sun.shadow.camera, { left: -reach, right: reach, top: reach, bottom: -reach, near: 0.1, far: 6 * reach + 10 });
    this.scene.add(sun, sun.target);
    const floorSize = Math.ceil(size + 4);
    const floor = new THREE.Mesh(new THREE.PlaneGeometry(floorSize, floorSize), new THREE.MeshStandardMaterial({ color: 0xdfe2e6 }));
    floor.rotation.x = -Math.PI / 2;
    floor.position.set(centre.x, 0, centre.z);
    floor.receiveShadow = true;
    const grid = new THREE.GridHelper(floorSize, floorSize, 0x9aa0a8, 0xc4c8ce);  // 1 m cells
    grid.position.set(centre.x, 0.001, centre.z);
    this.scene.add(floor, grid);
    this.figures = Array.from({ length: spec.persons }, (_, p) => new Figure(this.scene, p));
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
    const distance = 1.1 * size + 1.8;  // the whole motion's extent in view, the people not tiny
    this.camera.position.set(centre.x + 0.45 * distance, 0.9 + 0.35 * distance, centre.z + 0.85 * distance);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(centre.x, 0.9, centre.z);
    this.controls.update();
    this.controls.addEventListener('change', () => this.draw());
    new ResizeObserver(() => this.resize()).observe(this.view);
    this.frame = 0;
  }

  resize() {
    const w = Math.max(1, this.view.clientWidth), h = Math.max(1, this.view.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.draw();
  }

  segmentAt(frame) {
    return this.spec.segments.find(s => frame >= s.start && frame < s.start + s.frames) || null;
  }

  show(frame) {
    this.frame = Math.min(frame, this.frames - 1);
    const stride = this.spec.persons * JOINTS * 3;
    this.figures.forEach((f, p) => f.pose(this.positions, this.frame * stride + p * JOINTS * 3));
    const segment = this.segmentAt(this.frame);
    const index = segment ? this.spec.segments.indexOf(segment) + 1 : 0;
    this.segmentLine.innerHTML = segment ? `<b>${index}/${this.spec.segments.length}</b> ` : '';
    this.segmentLine.append(segment ? segment.text : '');
    this.drawTimeline();
    this.drawClosest();
    this.draw();
  }

  draw() {
    this.renderer.render(this.scene, this.camera);
  }

  // Segments as bands, window seams as ticks, the current frame as a line.
  drawTimeline() {
    const c = this.timeline, g = c.getContext('2d');
    c.width = c.clientWidth * devicePixelRatio;
    c.height = c.clientHeight * devicePixelRatio;
    const x = f => (f / Math.max(1, this.frames - 1)) * c.width;
    g.clearRect(0, 0, c.width, c.height);
    this.spec.segments.forEach((s, i) => {
      g.fillStyle = i % 2 ? '#c9d6ea' : '#dfe7f3';
      g.fillRect(x(s.start), 0, x(s.start + s.frames) - x(s.start), c.height);
    });
    g.fillStyle = '#c0392b';
    for (const seam of this.spec.seams) g.fillRect(x(seam) - devicePixelRatio, 0, 2 * devicePixelRatio, c.height);
    g.fillStyle = '#111';
    g.fillRect(x(this.frame) - devicePixelRatio, 0, 2 * devicePixelRatio, c.height);
  }

  // The closest distance between the people over time, with the current frame marked.
  drawClosest() {
    if (!this.plot) return;
    const c = this.plot, g = c.getContext('2d');
    c.width = c.clientWidth * devicePixelRatio;
    c.height = c.clientHeight * devicePixelRatio;
    const top = Math.max(0.5, ...this.closest);
    const x = f => (f / Math.max(1, this.frames - 1)) * c.width, y = d => c.height - (d / top) * (c.height - 14 * devicePixelRatio);
    g.clearRect(0, 0, c.width, c.height);
    g.strokeStyle = '#2c3e50';
    g.lineWidth = 1.5 * devicePixelRatio;
    g.beginPath();
    this.closest.forEach((d, f) => (f ? g.lineTo(x(f), y(d)) : g.moveTo(x(f), y(d))));
    g.stroke();
    g.fillStyle = '#111';
    g.fillRect(x(this.frame) - devicePixelRatio, 0, 2 * devicePixelRatio, c.height);
    g.font = `${11 * devicePixelRatio}px system-ui`;
    g.fillText(`closest distance ${this.closest[this.frame].toFixed(3)} m (max ${top.toFixed(2)} m)`, 4, 11 * devicePixelRatio);
  }

  // Mean and variance of the canvas's luminance, and its pixels, for the self-test.
  pixels() {
    this.draw();
    const gl = this.renderer.getContext(), w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let sum = 0, sum2 = 0;
    for (let i = 0; i < px.length; i += 4) {
      const l = 0.299 * px[i] + 0.587 * px[i + 1] + 0.114 * px[i + 2];
      sum += l;
      sum2 += l * l;
    }
    const n = px.length / 4, mean = sum / n;
    return { px, mean, variance: sum2 / n - mean * mean };
  }
}

document.title = data.title;
document.getElementById('title').textContent = data.title;
const container = document.getElementById('panels');
container.style.gridTemplateColumns = `repeat(${Math.min(data.panels.length, 3)}, 1fr)`;
const panels = data.panels.map((spec, i) => new Panel(spec, i, container));
const frames = Math.max(...panels.map(p => p.frames));
const scrubber = document.getElementById('scrubber'), play = document.getElementById('play'), speed = document.getElementById('speed');
const label = document.getElementById('frame-label');
scrubber.max = frames - 1;
document.getElementById('frame-count').textContent = `${frames} frames at ${data.fps} fps`;

let frame = 0, playing = true, clock = 0;
function setFrame(f) {
  frame = Math.max(0, Math.min(frames - 1, Math.round(f)));
  scrubber.value = frame;
  label.textContent = `frame ${frame + 1} / ${frames} (${(frame / data.fps).toFixed(2)} s)`;
  for (const p of panels) p.show(frame);
}
function setPlaying(on) {
  playing = on;
  play.textContent = on ? 'Pause' : 'Play';
}
scrubber.addEventListener('input', () => { setPlaying(false); setFrame(Number(scrubber.value)); });
play.addEventListener('click', () => setPlaying(!playing));
document.addEventListener('keydown', e => {
  if (e.key === ' ') { setPlaying(!playing); e.preventDefault(); }
  if (e.key === 'ArrowRight') { setPlaying(false); setFrame(frame + 1); }
  if (e.key === 'ArrowLeft') { setPlaying(false); setFrame(frame - 1); }
});

let last = performance.now();
function tick(now) {
  if (playing) {
    clock += ((now - last) / 1000) * data.fps * Number(speed.value);
    if (clock >= 1) {
      const steps = Math.floor(clock);
      clock -= steps;
      setFrame((frame + steps) % frames);
    }
  }
  last = now;
  requestAnimationFrame(tick);
}

const options = new URLSearchParams(location.hash.slice(1));
for (const p of panels) p.resize();
setFrame(Number(options.get('frame') || 0));
if (options.has('frame') || options.has('selftest')) setPlaying(false);
requestAnimationFrame(tick);

// #selftest: the picture is not blank, stepping the scrubber changes it, the frame count is the
// motion's, and nothing went to the console as an error.
if (options.has('selftest')) {
  const before = panels[0].pixels();
  scrubber.value = Math.floor((frames - 1) / 2);
  scrubber.dispatchEvent(new Event('input'));
  const after = panels[0].pixels();
  let changed = 0;
  for (let i = 0; i < before.px.length; i += 4) {
    if (Math.abs(before.px[i] - after.px[i]) + Math.abs(before.px[i + 1] - after.px[i + 1]) + Math.abs(before.px[i + 2] - after.px[i + 2]) > 24) ++changed;
  }
  document.getElementById('selftest').textContent = JSON.stringify({
    panels: panels.length, frames, frame_count_text: document.getElementById('frame-count').textContent,
    frame_after_step: frame, luminance_variance: before.variance, changed_pixel_fraction: changed / (before.px.length / 4),
    errors: window.viewerErrors,
  });
}
