// The control panel: shader switcher, environment picker, view options and a parameter
// panel generated from each shader's parameter schema (envshade.render.params), with ramps
// edited as colour stops. Values go to the server, which checks them as `envshade render`
// does; its message is shown when one is refused.

// Slider ranges where the schema gives no bounds (or only one).
const RANGES = {
  roughness: [0, 1], metalness: [0, 1], fresnel: [0, 1], f0: [0, 1], ior: [1, 2.5],
  dispersion: [0, 0.1], outline: [0, 8], edges: [0, 6], edge_depth: [0, 0.5],
  edge_normal: [0, 1], shininess: [1, 200], lights: [1, 256],
};

function el(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  kids.forEach((c) => e.append(c));
  return e;
}

const enc = (x) => {
  const c = Math.min(1, Math.max(0, x));
  return c <= 0.0031308 ? 12.92 * c : 1.055 * c ** (1 / 2.4) - 0.055;
};
// Linear RGB -> '#rrggbb' (sRGB-encoded, as parse_color decodes it).
export function hex(rgb) {
  return `#${rgb.map((x) => Math.round(enc(x) * 255).toString(16).padStart(2, '0')).join('')}`;
}

function row(label, help, ...inputs) {
  return el('label', { class: 'row', title: help || '' }, el('span', { text: label }), ...inputs);
}

function numberInput(name, value, kind, onset, spec = {}) {
  const guess = RANGES[name] || [0, Math.max(1, 2 * Math.abs(value))];
  const lo = spec.lo ?? guess[0];
  const hi = spec.hi !== null && spec.hi !== undefined && spec.hi - lo <= 1000 ? spec.hi : guess[1];
  const step = kind === 'int' ? 1 : (hi - lo) / 200;
  const box = el('input', { type: 'number', step: String(step), value: String(value), name });
  const slider = el('input', { type: 'range', min: lo, max: hi, step, value: String(value) });
  slider.addEventListener('input', () => { box.value = slider.value; onset(Number(slider.value)); });
  box.addEventListener('change', () => { slider.value = box.value; onset(Number(box.value)); });
  return [slider, box];
}

// Ramp editor: a preview strip and one colour swatch per stop (with a position when the
// ramp interpolates); + adds a stop, x removes one. Sends "#c1,#c2,..." or "p:#c,...".
function rampEditor(name, table, onset) {
  const positioned = table.length > 16;
  let stops = positioned
    ? [0, 0.25, 0.5, 0.75, 1].map((p) => ({ pos: p, color: hex(table[Math.round(p * (table.length - 1))]) }))
    : table.map((c) => ({ pos: null, color: hex(c) }));
  const box = el('div', { class: 'ramp', 'data-param': name });
  const strip = el('div', { class: 'strip' });
  const list = el('div', { class: 'stops' });
  const send = () => {
    const text = stops.map((s) => (s.pos === null ? s.color : `${s.pos}:${s.color}`)).join(',');
    paint();
    onset(text);
  };
  const paint = () => {
    const cols = stops.map((s) => s.color);
    strip.style.background = stops.some((s) => s.pos !== null)
      ? `linear-gradient(to right, ${stops.map((s) => `${s.color} ${100 * s.pos}%`).join(',')})`
      : `linear-gradient(to right, ${cols.map((c, i) => `${c} ${(100 * i) / cols.length}% ${(100 * (i + 1)) / cols.length}%`).join(',')})`;
  };
  const render = () => {
    list.replaceChildren(...stops.map((s, i) => {
      const c = el('input', { type: 'color', value: s.color, 'data-stop': String(i) });
      c.addEventListener('input', () => { s.color = c.value; send(); });
      const kids = [c];
      if (s.pos !== null) {
        const p = el('input', { type: 'number', min: 0, max: 1, step: 0.01, value: String(s.pos), class: 'pos' });
        p.addEventListener('change', () => { s.pos = Number(p.value); send(); });
        kids.push(p);
      }
      kids.push(el('button', { text: '×', title: 'remove this stop', onclick: () => {
        if (stops.length > 1) { stops.splice(i, 1); render(); send(); }
      } }));
      return el('span', { class: 'stop' }, ...kids);
    }), el('button', { text: '+', title: 'add a stop', onclick: () => {
      const lastStop = stops[stops.length - 1];
      stops.push({ pos: lastStop.pos === null ? null : 1, color: lastStop.color });
      render(); send();
    } }));
    paint();
  };
  render();
  box.append(strip, list);
  return box;
}

function paramWidget(viewer, k, name, spec) {
  const o = viewer.objects[k];
  const value = o.params[name];
  const set = (v) => viewer.setParam(k, name, v).catch(() => {});
  const kind = spec.kind;
  if (kind === 'float' || kind === 'int') return row(name, spec.help, ...numberInput(name, value, kind, set, spec));
  if (kind === 'color') {
    const c = el('input', { type: 'color', value: hex(value), name });
    c.addEventListener('input', () => set(c.value));
    return row(name, spec.help, c);
  }
  if (kind === 'ramp') {
    return el('div', { class: 'row ramprow', title: spec.help }, el('span', { text: name }),
      rampEditor(name, o.rampTables[name], set));
  }
  if (kind.startsWith('choice:')) {
    const s = el('select', { name }, ...kind.slice(7).split('/').map((c) => el('option', { value: c, text: c })));
    s.value = value;
    s.addEventListener('change', () => set(s.value));
    return row(name, spec.help, s);
  }
  const t = el('input', { type: 'text', name, value: Array.isArray(value) ? value.map((x) => x.toFixed(3)).join(',') : String(value) });
  t.addEventListener('change', () => set(t.value));
  return row(name, spec.help, t);
}

// Environment rotation, exposure, tone map and background: view options, no round trip.
function viewRows(viewer) {
  const redraw = () => viewer.redraw();
  const rot = el('input', { type: 'range', id: 'env-rotation', min: -180, max: 180, step: 1, value: viewer.envRotate[0] });
  rot.addEventListener('input', () => { viewer.envRotate[0] = Number(rot.value); redraw(); });
  const [gainSlider, gainBox] = numberInput('env-intensity', viewer.envIntensity, 'float', (v) => { viewer.envIntensity = Math.max(0, v); redraw(); });
  gainSlider.min = 0; gainSlider.max = 4; gainSlider.step = 0.05;
  const [expSlider, expBox] = numberInput('exposure', viewer.exposure, 'float', (v) => { viewer.exposure = v; redraw(); });
  expSlider.min = -8; expSlider.max = 8; expSlider.step = 0.05;
  const tm = el('select', { id: 'tonemap' }, ...['aces', 'reinhard', 'clamp'].map((t) => el('option', { value: t, text: t })));
  tm.value = viewer.tonemap;
  tm.addEventListener('change', () => { viewer.tonemap = tm.value; redraw(); });
  const bg = viewer.background;
  const bgColor = el('input', { type: 'color', value: Array.isArray(bg) ? hex(bg) : '#000000' });
  const bgKind = el('select', { id: 'bg-kind' }, ...['env', 'colour', 'none'].map((t) => el('option', { value: t, text: t })));
  bgKind.value = Array.isArray(bg) ? 'colour' : bg;
  const setBg = () => {
    const h = bgColor.value;
    const lin = [1, 3, 5].map((i) => { const c = parseInt(h.slice(i, i + 2), 16) / 255; return c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4; });
    viewer.background = bgKind.value === 'colour' ? lin : bgKind.value;
    redraw();
  };
  bgKind.addEventListener('change', setBg);
  bgColor.addEventListener('input', () => { bgKind.value = 'colour'; setBg(); });
  return [
    row('env rotation', 'turn the environment about +Y (degrees)', rot),
    row('env intensity', 'multiplier of the environment radiance', gainSlider, gainBox),
    row('exposure', 'stops', expSlider, expBox),
    row('tone map', '', tm),
    row('background', 'environment, a colour (shown exactly) or none (transparent)', bgKind, bgColor),
  ];
}

// The control panel of VIEWER in the element PANEL, built once the first frame is drawn.
export function buildPanel(viewer, panel) {
  const schema = viewer.doc.schema;
  const params = el('div', { id: 'params' });
  let current = 0;
  const fillParams = () => {
    const o = viewer.objects[current];
    if (!o.params) return;
    params.replaceChildren(...Object.entries(schema[o.shader]).map(([n, s]) => paramWidget(viewer, current, n, s)));
  };
  const shaderSel = el('select', { id: 'shader' }, ...Object.keys(schema).map((s) => el('option', { value: s, text: s })));
  shaderSel.addEventListener('change', () => viewer.setShader(current, shaderSel.value).then(fillParams, () => {}));
  const objSel = el('select', { id: 'object' }, ...viewer.doc.objects.map((o, i) => el('option', { value: i, text: o.name })));
  objSel.addEventListener('change', () => { current = Number(objSel.value); shaderSel.value = viewer.objects[current].shader; fillParams(); });
  const envSel = el('select', { id: 'env' });
  const fillEnvs = () => {
    envSel.replaceChildren(...viewer.envList.map((e) => el('option', { value: e.id, text: e.name })));
    envSel.value = String(viewer.envId);
  };
  envSel.addEventListener('change', () => viewer.setEnv(Number(envSel.value)).then(fillParams, () => {}));
  const redraw = () => viewer.redraw();
  const toggle = (id, name, on) => {
    const box = el('input', { type: 'checkbox', id });
    box.addEventListener('change', () => viewer.setParam(current, name, box.checked ? on : 0).then(fillParams, () => {}));
    viewer.listeners.push(() => { const o = viewer.objects[current]; if (o.params) box.checked = o.params[name] > 0; });
    return box;
  };
  const timing = el('span', { id: 'frame-time' });
  const cmd = el('textarea', { id: 'command', readonly: '', rows: 4 });
  viewer.listeners.push((what) => {
    if (what === 'envs') fillEnvs();
    if (envSel.value !== String(viewer.envId)) envSel.value = String(viewer.envId);
    timing.textContent = `${viewer.frameMs.toFixed(1)} ms/frame (${viewer.frames} frames)`;
    cmd.value = viewer.command();
  });
  const shot = () => {
    const a = el('a', { href: viewer.png(), download: 'envshade-view.png' });
    a.click();
  };
  const copy = () => {
    cmd.value = viewer.command();
    cmd.select();
    (navigator.clipboard ? navigator.clipboard.writeText(cmd.value) : Promise.reject()).catch(() => document.execCommand('copy'));
  };
  const status = el('div', { id: 'status-line' });
  viewer.status = (msg) => { status.textContent = msg; status.className = msg ? 'error' : ''; };
  viewer.status(viewer.message);
  panel.append(
    el('h2', { text: 'envshade view' }),
    ...(viewer.doc.objects.length > 1 ? [row('object', '', objSel)] : []),
    row('shader', 'the GLSL program of the object', shaderSel),
    row('environment', 'drop a .hdr/.exr file on the page to add one', envSel),
    ...viewRows(viewer),
    row('outlines', 'inverted-hull outlines', toggle('outlines', 'outline', 2)),
    row('edges', 'screen-space edges', toggle('edges', 'edges', 1)),
    el('h3', { text: 'parameters' }), params,
    el('div', { class: 'buttons' },
      el('button', { id: 'screenshot', text: 'screenshot', onclick: shot }),
      el('button', { id: 'copy', text: 'copy command', onclick: copy }),
      el('button', { id: 'reset', text: 'reset view', onclick: () => { viewer.orbit.reset(); redraw(); } })),
    cmd, timing, status,
    el('p', { class: 'help', text: 'drag: orbit · right/shift-drag: pan · wheel/pinch: zoom · arrows, +/-, R: keys' }),
  );
  // Built after the first frame (main.js): filled now, kept current by the listeners.
  shaderSel.value = viewer.objects[current].shader;
  fillEnvs();
  fillParams();
  viewer.listeners.forEach((f) => f('frame'));
}
