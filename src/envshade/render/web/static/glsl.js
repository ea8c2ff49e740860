// The renderer's own .glsl files, fetched from the server with #include lines expanded (by
// envshade.render.gl.context.load_shader, as moderngl compiles them), the desktop
// "#version 330 core" line replaced by the WebGL2 header: "#version 300 es" and precisions.

const SHIM = [
  '#version 300 es',
  'precision highp float;',
  'precision highp int;',
  'precision highp sampler2D;',
  'precision highp samplerCube;',
].join('\n');
const cache = new Map();

// The server sends each source as moderngl compiles it (#include lines already expanded).
async function raw(name) {
  if (!cache.has(name)) {
    cache.set(name, fetch(`shaders/${name}`).then((r) => {
      if (!r.ok) throw new Error(`shader ${name}: HTTP ${r.status}`);
      return r.text();
    }));
  }
  return cache.get(name);
}

// The WebGL2 source of render/gl/shaders/NAME.
export async function source(name) {
  const src = await raw(name);
  const lines = src.split('\n');
  if (!/^#version\s+330/.test(lines[0])) throw new Error(`${name}: expected #version 330 first`);
  lines[0] = SHIM;
  return lines.join('\n');
}

function compile(gl, type, src) {
  const s = gl.createShader(type);
  gl.shaderSource(s, src);
  gl.compileShader(s);
  return s;
}

// A linked program of VERT.vert.glsl + FRAG.frag.glsl with in_position at 0, in_normal at 1.
// Only the link status is asked for (each query waits for the GPU process); the shaders'
// own logs are read when it failed.
export async function program(gl, vert, frag) {
  const [vs, fs] = await Promise.all([source(`${vert}.vert.glsl`), source(`${frag}.frag.glsl`)]);
  const p = gl.createProgram();
  const shaders = [[vert, compile(gl, gl.VERTEX_SHADER, vs)],
    [frag, compile(gl, gl.FRAGMENT_SHADER, fs)]];
  shaders.forEach(([, s]) => gl.attachShader(p, s));
  gl.bindAttribLocation(p, 0, 'in_position');
  gl.bindAttribLocation(p, 1, 'in_normal');
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
    for (const [name, s] of shaders) {
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
        throw new Error(`${name}: ${gl.getShaderInfoLog(s)}`);
      }
    }
    throw new Error(`${vert}+${frag}: ${gl.getProgramInfoLog(p)}`);
  }
  // Active uniforms: name -> {loc, type}; every sampler gets its own texture unit (as the
  // renderer's sampler_units), set once here.
  const uniforms = new Map(), units = new Map();
  const samplers = new Set([gl.SAMPLER_2D, gl.SAMPLER_CUBE, gl.SAMPLER_3D, gl.SAMPLER_2D_ARRAY]);
  const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
  gl.useProgram(p);
  for (let i = 0; i < n; i++) {
    const info = gl.getActiveUniform(p, i);
    const loc = gl.getUniformLocation(p, info.name);
    if (loc === null) continue; // a member of a uniform block
    const base = info.name.replace(/\[0\]$/, '');
    uniforms.set(base, { loc, type: info.type });
    if (samplers.has(info.type)) {
      units.set(base, { unit: units.size, target: info.type === gl.SAMPLER_CUBE ? gl.TEXTURE_CUBE_MAP : gl.TEXTURE_2D });
      gl.uniform1i(loc, units.get(base).unit);
    }
  }
  gl.useProgram(null);
  return { program: p, uniforms, units };
}
