// The viewer page: loads the scene and the environments from the server, keeps the camera,
// the materials and the view options, and redraws on change. window.envshade is its handle
// (frames drawn, the camera, the "copy command" line, a PNG of the canvas) for tests.

import { Orbit, apply3, lookAt, perspective, rotationMatrix, transpose3 } from './camera.js';
import { source } from './glsl.js';
import { Renderer } from './renderer.js';
import { buildPanel } from './ui.js';
import { attachControls } from './controls.js';

// Milliseconds since navigation at which each step of the first frame ended (the bench reads
// them as window.envshade.marks).
const marks = {};
function mark(name) { if (!(name in marks)) marks[name] = performance.now(); }
mark('script');

async function getJSON(url, init) {
  const r = await fetch(url, init);
  const doc = await r.json();
  if (!r.ok) throw new Error(doc.error || `${url}: HTTP ${r.status}`);
  return doc;
}

// Binary downloads, each requested once: the first frame's are started before the GL
// context exists (creating it takes a while under SwiftShader).
const downloads = new Map();
function download(url) {
  if (!downloads.has(url)) {
    downloads.set(url, fetch(url).then(async (r) => {
      if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
      return { buffer: await r.arrayBuffer(), headers: r.headers };
    }));
  }
  return downloads.get(url);
}

async function getHalves(url) {
  const { buffer, headers } = await download(url);
  downloads.delete(url); // uploaded once; do not keep the bytes
  return { data: new Uint16Array(buffer), headers };
}

function material(shader, params, env) {
  return getJSON('api/material', {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ shader, params, env }),
  });
}

function prefetch(doc) {
  for (const o of doc.objects) {
    o.early = material(o.shader, o.params, 0); // the first binding, asked for at once
    o.early.catch(() => {}); // (load() reports its error)
    download(`api/mesh/${o.mesh}/vertices`);
    download(`api/mesh/${o.mesh}/indices`);
  }
  download('api/env/0/cube');
  const names = ['mesh.vert', 'fullscreen.vert', 'display.frag', 'skybox.frag',
    ...doc.objects.map((o) => `${o.shader}.frag`)];
  names.forEach((n) => source(`${n}.glsl`).catch(() => {}));
}

function quote(s) {
  return /^[\w@%+=:,./#-]+$/.test(s) ? s : `'${String(s).replace(/'/g, `'"'"'`)}'`;
}

function num(x) { return String(Number(x.toPrecision(10))); }

// Multisampled frames slower than this are preceded by a quick one (Viewer.redraw).
const QUICK_ABOVE_MS = 50;

export class Viewer {
  constructor(doc, canvas, renderer) {
    this.doc = doc;
    this.canvas = canvas;
    this.renderer = renderer || new Renderer(canvas);
    this.renderer.setSize(doc.size[0], doc.size[1], doc.msaa);
    this.orbit = new Orbit(doc.orbit);
    this.exposure = doc.exposure;
    this.tonemap = doc.tonemap;
    this.background = doc.background;
    this.envRotate = [...doc.env_rotate]; // yaw, pitch, roll degrees (--env-rotate)
    this.envIntensity = doc.env_intensity;
    this.envId = 0;
    this.envList = [...doc.envs];
    this.envCache = new Map();
    this.frames = 0;
    this.frameMs = 0;
    this.listeners = [];
    this.message = ''; // the last status line, kept until the panel shows it
    this.status = (msg) => { this.message = msg; };
  }

  async load() {
    // Everything the first frame needs, requested at once: meshes, materials, the
    // environment's textures and the programs (compiled while the rest downloads).
    const r = this.renderer;
    this.objects = this.doc.objects.map((o) => ({
      ...o, model: o.transform, given: { ...o.params },
    }));
    const jobs = this.objects.map(async (o) => {
      const [v, i] = await Promise.all(['vertices', 'indices'].map(async (part) => {
        const url = `api/mesh/${o.mesh}/${part}`;
        const { buffer } = await download(url);
        downloads.delete(url);
        return buffer;
      }));
      mark('mesh data');
      o.mesh = r.mesh(new Float32Array(v), new Uint32Array(i));
      mark('mesh upload');
    });
    const resolved = Promise.all(this.objects.map((o) => this.resolve(o)));
    jobs.push(this.env(this.envId, new Set()), resolved.then(() => this.env(this.envId, this.needs())));
    const progs = [...new Set(this.objects.map((o) => o.shader))].map((s) => r.prog('mesh', s));
    progs.push(r.prog('fullscreen', 'display'), r.prog('fullscreen', 'skybox'));
    jobs.push(Promise.all(progs).then(() => mark('programs')));
    jobs.push(resolved.then(() => mark('materials')));
    await Promise.all(jobs);
    mark('inputs');
    await this.redraw();
    mark('first frame');
    if (this.objects.some((o) => o.params.dynamic > 0)) {
      this.status('dynamic reflections (dynamic=1) are drawn by envshade render only: here the mirror sees the environment');
    }
  }

  // Environment textures, fetched once each: the cube always, the rest when a shader asks.
  env(id, needs) {
    if (!this.envCache.has(id)) this.envCache.set(id, { jobs: {} });
    const e = this.envCache.get(id), r = this.renderer;
    const once = (kind, fn) => { if (!e.jobs[kind]) e.jobs[kind] = fn(); return e.jobs[kind]; };
    const cube = (kind) => getHalves(`api/env/${id}/${kind}`).then(({ data, headers }) => (
      { sizes: headers.get('x-sizes').split(',').map(Number), data }));
    const jobs = [once('cube', () => cube('cube').then(({ sizes, data }) => {
      mark('cube data');
      e.cube = r.cube(sizes, data);
      mark('cube upload');
    }))];
    if (needs.has('irradiance')) {
      jobs.push(once('irradiance', () => cube('irradiance').then(({ sizes, data }) => {
        e.irradiance = r.cube(sizes, data);
      })));
    }
    if (needs.has('specular')) {
      jobs.push(once('specular', () => cube('specular').then(({ sizes, data }) => {
        let off = 0;
        e.specular = sizes.map((n) => {
          const t = r.cube([n], data.subarray(off, off + 6 * n * n * 3));
          off += 6 * n * n * 3;
          return t;
        });
      })));
      jobs.push(once('lut', () => getHalves(`api/env/${id}/lut`).then(({ data, headers }) => {
        const [w, h] = headers.get('x-size').split('x').map(Number);
        e.lut = r.table(w, h, 2, data, 'linear');
      })));
    }
    return Promise.all(jobs).then(() => e);
  }

  // The environment inputs the objects' bindings use (the cube is always loaded).
  needs() {
    return new Set(this.objects.flatMap((o) => (o.binding ? o.binding.needs : [])));
  }

  // Resolve an object's parameters and record its binding on the server (the renderer's
  // own checks, ramps and environment inputs).
  async resolve(o) {
    const early = o.early;
    o.early = null;
    const doc = await (early || material(o.shader, o.given, this.envId));
    o.params = doc.params;
    o.binding = doc;
    o.rampTables = doc.ramp_tables || {};
    (o.rampTextures || []).forEach((t) => this.renderer.gl.deleteTexture(t));
    o.rampTextures = doc.ramps.map((r) => this.renderer.ramp(r.rows, r.filter));
  }

  async update(fn) {
    try {
      await fn();
      this.status('');
      await this.redraw();
    } catch (err) {
      this.status(String(err.message || err));
      throw err;
    }
  }

  setParam(k, name, value) {
    return this.update(async () => {
      const o = this.objects[k];
      const given = { ...o.given, [name]: value };
      const prev = o.given;
      o.given = given;
      try { await this.resolve(o); } catch (err) { o.given = prev; throw err; }
    });
  }

  setShader(k, shader) {
    return this.update(async () => {
      const o = this.objects[k];
      const prev = [o.shader, o.given];
      o.shader = shader;
      o.given = {};
      try { await this.resolve(o); } catch (err) { [o.shader, o.given] = prev; throw err; }
    });
  }

  setEnv(id) {
    return this.update(async () => {
      this.envId = id;
      await Promise.all(this.objects.map((o) => this.resolve(o)));
    });
  }

  async upload(file) {
    const doc = await getJSON('api/upload', {
      method: 'POST', headers: { 'x-filename': file.name }, body: file,
    });
    this.envList.push(doc);
    this.listeners.forEach((f) => f('envs'));
    await this.setEnv(doc.id);
  }

  // The frame's matrices and the environment's frame: a map turned by R is looked up in
  // direction R^T d (u_env_rotation), and its brightest texel lies in world direction R d.
  frameDesc(env) {
    const [w, h] = this.renderer.size;
    const o = this.orbit;
    const r = rotationMatrix(...this.envRotate);
    return { objects: this.objects, env, eye: o.eye(), view: lookAt(o.eye(), o.target),
      proj: perspective((o.fov * Math.PI) / 180, w / h, o.near(), o.far()),
      background: this.background, exposure: this.exposure, tonemap: this.tonemap,
      envRotation: transpose3(r), envIntensity: this.envIntensity,
      envToWorld: (d) => apply3(r, d) };
  }

  // Progressive anti-aliasing: where multisampled frames are slow (SwiftShader on a CPU),
  // the view is first drawn without multisampling, then, once no input is pending, again
  // with it; so are the first frame and the frames of a drag.
  quickFirst() {
    return this.renderer.samples > 1 && !(this.sharpMs <= QUICK_ABOVE_MS);
  }

  async redraw() {
    if (this.drawing) { this.again = true; return this.drawing; }
    this.drawing = (async () => {
      let quick = this.quickFirst();
      do {
        this.again = false;
        const env = await this.env(this.envId, this.needs());
        const t0 = performance.now();
        await this.renderer.draw(this.frameDesc(env), quick);
        mark('first frame submitted');
        const gl = this.renderer.gl;
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4)); // wait for it
        this.frameMs = performance.now() - t0;
        if (!quick) this.sharpMs = this.frameMs;
        mark('first frame');
        if (!quick) mark('first anti-aliased frame');
        this.frames += 1;
        this.listeners.forEach((f) => f('frame'));
        if (this.again) quick = this.quickFirst();
        else if (quick) [quick, this.again] = [false, true];
      } while (this.again);
    })();
    try { await this.drawing; } finally { this.drawing = null; }
  }

  // The `envshade render` line that draws the current view.
  command() {
    const c = this.doc.command, o = this.orbit, [w, h] = this.renderer.size;
    const args = ['envshade', 'render'];
    if (c.scene) args.push('--scene', c.scene);
    else args.push('--model', c.model);
    const env = this.envList.find((e) => e.id === this.envId);
    if (env && env.spec) args.push('--env', env.spec);
    if (c.layout && c.layout !== 'auto' && this.envId === 0) args.push('--layout', c.layout);
    if (!c.scene) {
      const obj = this.objects[0];
      args.push('--shader', obj.shader);
      for (const [k, v] of Object.entries(obj.given)) {
        const text = Array.isArray(v) ? v.map((x) => (Array.isArray(x) ? x.join(' ') : x)).join(',') : v;
        args.push('--param', `${k}=${text}`);
      }
    }
    if (c.detail !== 16) args.push('--detail', String(c.detail));
    args.push('--camera', [o.azimuth, o.elevation, o.distance].map(num).join(','));
    args.push('--target', o.target.map(num).join(','));
    args.push('--fov', num(o.fov), '--size', `${w}x${h}`);
    if (this.exposure) args.push('--exposure', num(this.exposure));
    if (this.tonemap !== 'aces') args.push('--tonemap', this.tonemap);
    if (this.doc.msaa !== 4) args.push('--msaa', String(this.doc.msaa));
    const bg = this.background;
    if (bg !== 'env' || (c.scene && this.doc.background !== 'env')) {
      args.push('--background', Array.isArray(bg) ? bg.map(num).join(',') : bg);
    }
    if (this.envRotate.some((a) => a) || (c.scene && this.doc.env_rotate.some((a) => a))) {
      args.push('--env-rotate', this.envRotate.map(num).join(','));
    }
    if (this.envIntensity !== 1 || (c.scene && this.doc.env_intensity !== 1)) {
      args.push('--env-intensity', num(this.envIntensity));
    }
    args.push('-o', 'view.png');
    return args.map(quote).join(' ');
  }

  png() { return this.canvas.toDataURL('image/png'); }
}

async function main() {
  const ui = new URLSearchParams(location.search).get('ui') !== '0';
  document.body.classList.toggle('bare', !ui);
  const canvas = document.getElementById('view');
  const api = { frames: 0, error: null, ready: false, marks };
  window.envshade = api;
  try {
    // The context was made as the page was parsed (index.html); the common programs are
    // compiled while the scene, the mesh and the cube download (preloaded), the scene's own
    // as soon as it names them.
    const state = getJSON('api/state');
    const renderer = new Renderer(canvas);
    marks.context = window.envshadeContext.made;
    renderer.prog('fullscreen', 'display').catch(() => {}); // (load() reports errors)
    renderer.prog('fullscreen', 'skybox').catch(() => {});
    const doc = await state;
    mark('state');
    doc.objects.forEach((o) => renderer.prog('mesh', o.shader).catch(() => {}));
    prefetch(doc);
    const viewer = new Viewer(doc, canvas, renderer);
    api.viewer = viewer;
    api.camera = () => viewer.orbit.get();
    api.command = () => viewer.command();
    api.png = () => viewer.png();
    viewer.listeners.push(() => { api.frames = viewer.frames; });
    attachControls(viewer, canvas);
    await viewer.load();
    // The panel and the canvas's checkerboard once the first frame is on screen: in a fresh
    // browser, their raster (Skia on SwiftShader, on the GPU process's thread that also runs
    // WebGL) compiles programs of its own, which would delay the frame.
    await new Promise((done) => requestAnimationFrame(() => setTimeout(done)));
    canvas.classList.add('drawn');
    if (ui) buildPanel(viewer, document.getElementById('panel'));
    api.ready = true;
  } catch (err) {
    api.error = String(err.message || err);
    const box = document.getElementById('status');
    box.textContent = api.error;
    box.classList.add('error');
    console.error(err);
  }
}

main();
