// The WebGL2 twin of envshade.render.gl.Renderer: the same programs, the same passes in the
// same order (objects, each after its back-face pre-pass where two-interface glass asks for
// one, hull outlines, sky at the far plane, screen-space edges from a normal + depth pre-pass
// at twice the size), drawn into a multisampled float framebuffer, resolved, then tone-mapped
// by display.frag.glsl, which also lays a background colour under the frame in display space
// (envshade.render.compose.display_pixels) or writes the coverage as alpha.

import * as M from './camera.js';
import { program } from './glsl.js';

function resolveTex(handle, env, obj) {
  const [kind, what, k] = handle.split(':');
  if (kind === 'ramp') return obj.rampTextures[Number(what)];
  if (kind === 'lut') return env.lut;
  if (kind === 'back') return what === 'position' ? obj.back[0] : obj.back[1];
  if (what === 'specular') return env.specular[Number(k)];
  return env[what]; // env:cube, env:irradiance
}
const TONEMAPS = { clamp: 0, reinhard: 1, aces: 2 };
// Screen-space edges are found at this many times the image size (passes.EDGE_SUPERSAMPLE).
const EDGE_SUPERSAMPLE = 2;

// Python's round(): halves to even (the renderer rounds the edge width so).
function roundHalfEven(x) {
  const r = Math.round(x);
  return Math.abs(x % 1) === 0.5 && r % 2 !== 0 ? r - 1 : r;
}

export class Renderer {
  constructor(canvas) {
    // The page made the context as it was parsed (index.html, with the viewer's attributes:
    // no antialias or depth of its own, straight alpha, the drawing buffer kept for
    // screenshots); getContext returns that one.
    const gl = canvas.getContext('webgl2');
    if (!gl) throw new Error('this browser has no WebGL2');
    if (!gl.getExtension('EXT_color_buffer_float')) {
      throw new Error('WebGL2 without EXT_color_buffer_float: cannot draw into float targets');
    }
    this.gl = gl;
    this.canvas = canvas;
    this.programs = new Map();
    this.empty = gl.createVertexArray();
    this.lightsUbo = gl.createBuffer();
    gl.bindBuffer(gl.UNIFORM_BUFFER, this.lightsUbo);
    gl.bufferData(gl.UNIFORM_BUFFER, 2 * 256 * 16, gl.DYNAMIC_DRAW);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  }

  async prog(vert, frag) {
    const key = `${vert}+${frag}`;
    if (!this.programs.has(key)) this.programs.set(key, program(this.gl, vert, frag));
    return this.programs.get(key);
  }

  // -- targets ---------------------------------------------------------------------------
  setSize(w, h, msaa) {
    const gl = this.gl;
    this.canvas.width = w;
    this.canvas.height = h;
    this.size = [w, h];
    // The sample counts this implementation offers for float colour (largest first).
    const counts = [...gl.getInternalformatParameter(gl.RENDERBUFFER, gl.RGBA32F, gl.SAMPLES)];
    this.samples = msaa > 1 ? Math.min(msaa, counts.length ? counts[0] : 0) : 0;
    const rb = (fmt, samples) => {
      const r = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, r);
      gl.renderbufferStorageMultisample(gl.RENDERBUFFER, samples, fmt, w, h);
      return r;
    };
    this.fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER,
      rb(gl.RGBA32F, this.samples));
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER,
      rb(gl.DEPTH_COMPONENT24, this.samples));
    this.check('frame');
    [this.resolveFbo, this.resolved] = this.floatTarget(w, h, false);
    // A single-sample target for the quick frames of progressive anti-aliasing (main.js).
    [this.quickFbo, this.quick] = this.samples ? this.floatTarget(w, h, true) : [null, null];
    this.targets = new Map(); // edge and back-face pre-passes, made when first drawn
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  // A pre-pass target: [framebuffer, N RGBA32F textures], with a depth buffer; made once.
  target(key, w, h, n) {
    if (!this.targets.has(key)) this.targets.set(key, this.floatTarget(w, h, true, n));
    return this.targets.get(key);
  }

  floatTarget(w, h, depth, n = 1) {
    const gl = this.gl;
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    const texs = [], attach = [];
    for (let k = 0; k < n; k++) {
      const tex = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, w, h);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
      gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + k, gl.TEXTURE_2D, tex, 0);
      texs.push(tex);
      attach.push(gl.COLOR_ATTACHMENT0 + k);
    }
    gl.drawBuffers(attach);
    if (depth) {
      const r = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, r);
      gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
      gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, r);
    }
    this.check('float target');
    return [fbo, ...texs];
  }

  check(what) {
    const gl = this.gl;
    const s = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
    if (s !== gl.FRAMEBUFFER_COMPLETE) throw new Error(`${what} framebuffer incomplete (${s})`);
  }

  // -- uploads ---------------------------------------------------------------------------
  mesh(vertices, indices) {
    const gl = this.gl;
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const vbo = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, vbo);
    gl.bufferData(gl.ARRAY_BUFFER, vertices, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 24, 0);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribPointer(1, 3, gl.FLOAT, false, 24, 12);
    const ibo = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    return { vao, count: indices.length };
  }

  // A half-float RGB cube from level sizes and their concatenated faces; mipmapped when
  // several levels are given (trilinear, as the moderngl renderer's env cube), else bilinear.
  cube(sizes, halves) {
    const gl = this.gl;
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_CUBE_MAP, tex);
    gl.texStorage2D(gl.TEXTURE_CUBE_MAP, sizes.length, gl.RGB16F, sizes[0], sizes[0]);
    let off = 0;
    sizes.forEach((n, level) => {
      for (let f = 0; f < 6; f++) {
        const face = halves.subarray(off, off + n * n * 3);
        gl.texSubImage2D(gl.TEXTURE_CUBE_MAP_POSITIVE_X + f, level, 0, 0, n, n, gl.RGB,
          gl.HALF_FLOAT, face);
        off += n * n * 3;
      }
    });
    const min = sizes.length > 1 ? gl.LINEAR_MIPMAP_LINEAR : gl.LINEAR;
    gl.texParameteri(gl.TEXTURE_CUBE_MAP, gl.TEXTURE_MIN_FILTER, min);
    gl.texParameteri(gl.TEXTURE_CUBE_MAP, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    return tex;
  }

  // A half-float 2D table (W x H, C channels, row 0 first), clamped to its edges.
  table(w, h, c, halves, filter) {
    const gl = this.gl;
    const fmt = { 1: [gl.R16F, gl.RED], 2: [gl.RG16F, gl.RG], 3: [gl.RGB16F, gl.RGB] }[c];
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, fmt[0], w, h, 0, fmt[1], gl.HALF_FLOAT, halves);
    const f = filter === 'nearest' ? gl.NEAREST : gl.LINEAR;
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, f);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, f);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return tex;
  }

  ramp(rows, filter) {
    return this.table(rows.length, 1, 3, toHalf(rows.flat()), filter);
  }

  // -- drawing ---------------------------------------------------------------------------
  bindTex(unit, target, tex) {
    const gl = this.gl;
    gl.activeTexture(gl.TEXTURE0 + unit);
    gl.bindTexture(target, tex);
  }

  // Set uniform NAME of program P when the compiler kept it (the renderer's set_uniform);
  // the GLSL type picks the call, so recorded bindings need no type tags.
  set(p, name, value) {
    const u = p.uniforms.get(name);
    if (!u) return;
    const gl = this.gl, v = typeof value === 'number' ? [value] : value;
    switch (u.type) {
      case gl.FLOAT: gl.uniform1fv(u.loc, v); break;
      case gl.FLOAT_VEC2: gl.uniform2fv(u.loc, v); break;
      case gl.FLOAT_VEC3: gl.uniform3fv(u.loc, v); break;
      case gl.FLOAT_VEC4: gl.uniform4fv(u.loc, v); break;
      case gl.FLOAT_MAT3: gl.uniformMatrix3fv(u.loc, true, v); break;
      case gl.FLOAT_MAT4: gl.uniformMatrix4fv(u.loc, true, v); break;
      default: gl.uniform1iv(u.loc, v.map(Math.round)); // int, bool, samplers
    }
  }

  // A texture to sampler NAME's own unit.
  texture(p, name, tex) {
    const s = p.units.get(name);
    if (!s || !tex) return;
    this.bindTex(s.unit, s.target, tex);
  }

  // Replay an object's recorded binding (envshade.render.web.binding) on program P.
  bindMaterial(p, obj, frame) {
    const gl = this.gl, env = frame.env;
    this.setEnvFrame(p, frame);
    for (const op of obj.binding.ops) {
      if (op.op === 'set') this.set(p, op.name, op.env_dir ? frame.envToWorld(op.value) : op.value);
      else if (op.op === 'texture') this.texture(p, op.name, resolveTex(op.tex, env, obj));
      else if (op.op === 'block') {
        const block = new Float32Array(2 * 256 * 4);
        op.dirs.forEach((d, j) => block.set(d, 4 * j));
        op.colors.forEach((c, j) => block.set(c, 4 * (256 + j)));
        gl.bindBuffer(gl.UNIFORM_BUFFER, this.lightsUbo);
        gl.bufferSubData(gl.UNIFORM_BUFFER, 0, block);
        gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, this.lightsUbo);
        const index = gl.getUniformBlockIndex(p.program, op.name);
        if (index !== gl.INVALID_INDEX) gl.uniformBlockBinding(p.program, index, 0);
      }
    }
  }

  // The environment's frame (common.glsl): world -> env rotation and radiance gain.
  setEnvFrame(p, frame) {
    this.set(p, 'u_env_rotation', frame.envRotation);
    this.set(p, 'u_env_intensity', frame.envIntensity);
  }

  setTransform(p, model, vp) {
    this.set(p, 'u_model', model);
    this.set(p, 'u_normal_matrix', M.normalMatrix(model));
    this.set(p, 'u_view_proj', vp);
  }

  // The programs a frame uses (compiled once each; a frame without edges compiles none).
  async programsFor(frame) {
    const edged = frame.objects.find((o) => o.params.edges > 0);
    const hull = frame.objects.some((o) => o.params.outline > 0);
    const back = frame.objects.some((o) => o.binding.needs.includes('backfaces'));
    const shaders = [...new Set(frame.objects.map((o) => o.shader))];
    const [progs, ...rest] = await Promise.all([
      Promise.all(shaders.map((s) => this.prog('mesh', s))),
      hull ? this.prog('outline', 'outline') : null,
      frame.background === 'env' ? this.prog('fullscreen', 'skybox') : null,
      edged ? this.prog('mesh', 'edgebuf') : null,
      edged ? this.prog('fullscreen', 'edges') : null,
      back ? this.prog('mesh', 'backface') : null,
      this.prog('fullscreen', 'display'),
    ]);
    const [outline, sky, edgeBuf, edges, backface, display] = rest;
    return { mesh: new Map(shaders.map((s, k) => [s, progs[k]])), outline, sky, edgeBuf,
      edges, backface, display, edged };
  }

  // One frame. frame: {objects, env, eye, view, proj, background: 'env' | 'none' | [r,g,b],
  // exposure, tonemap, envRotation (row-major 3x3 world -> env), envIntensity, envToWorld};
  // every object {mesh, model, shader, params, binding, rampTextures}. quick: without the
  // multisampling (where there is any), into the single-sample target.
  async draw(frame, quick = false) {
    const gl = this.gl, [w, h] = this.size;
    const P = await this.programsFor(frame);
    const vp = M.mul(frame.proj, frame.view);
    quick = quick && this.quickFbo !== null;
    this.frameFbo = quick ? this.quickFbo : this.fbo;
    gl.frontFace(gl.CCW);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.frameFbo);
    gl.viewport(0, 0, w, h);
    gl.clearColor(0, 0, 0, 0); // the sky covers it; else the coverage becomes alpha
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.depthFunc(gl.LESS);
    for (const o of frame.objects) this.drawObject(P, o, frame, vp);
    this.drawOutlines(P.outline, frame.objects.filter((o) => o.params.outline > 0), vp);
    if (frame.background === 'env') this.drawSky(P.sky, frame);
    if (P.edged) this.drawEdges(P, P.edged.params, frame, vp);
    if (!quick) {
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, this.fbo);
      gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, this.resolveFbo);
      gl.blitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    this.drawDisplay(P.display, frame, quick ? this.quick : this.resolved);
  }

  drawObject(P, o, frame, vp) {
    const gl = this.gl, [w, h] = this.size;
    if (o.binding.needs.includes('backfaces')) {
      o.back = this.drawBackfaces(P.backface, o, frame, vp);
      gl.bindFramebuffer(gl.FRAMEBUFFER, this.frameFbo);
      gl.viewport(0, 0, w, h);
    }
    const p = P.mesh.get(o.shader);
    gl.useProgram(p.program);
    this.setTransform(p, o.model, vp);
    this.set(p, 'u_camera_pos', frame.eye);
    this.bindMaterial(p, o, frame);
    gl.enable(gl.DEPTH_TEST);
    gl.bindVertexArray(o.mesh.vao);
    gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
    gl.disable(gl.DEPTH_TEST);
  }

  // Inverted-hull outlines: back faces pushed out by a constant screen width.
  drawOutlines(p, hull, vp) {
    if (!hull.length) return;
    const gl = this.gl;
    gl.useProgram(p.program);
    gl.enable(gl.CULL_FACE);
    gl.enable(gl.DEPTH_TEST);
    gl.cullFace(gl.FRONT);
    for (const o of hull) {
      this.setTransform(p, o.model, vp);
      this.set(p, 'u_viewport', this.size);
      this.set(p, 'u_width', o.params.outline);
      this.set(p, 'u_color', o.params.outline_color);
      gl.bindVertexArray(o.mesh.vao);
      gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
    }
    gl.cullFace(gl.BACK);
    gl.disable(gl.CULL_FACE);
    gl.disable(gl.DEPTH_TEST);
  }

  drawSky(p, frame) {
    const gl = this.gl;
    const rot = [...frame.view];
    rot[3] = rot[7] = rot[11] = 0;
    gl.useProgram(p.program);
    this.texture(p, 'u_env', frame.env.cube);
    this.set(p, 'u_inv_view_proj_rot', M.invert(M.mul(frame.proj, rot)));
    this.setEnvFrame(p, frame);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LEQUAL);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.depthFunc(gl.LESS);
    gl.disable(gl.DEPTH_TEST);
  }

  // OBJECTS into the pre-pass target FBO (cleared) with mesh program P, depth-tested, with
  // CULL faces culled (passes.draw_buffer).
  drawBuffer(p, fbo, size, objects, frame, vp, cull) {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.viewport(0, 0, size[0], size[1]);
    gl.clearColor(0, 0, 0, 0);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.useProgram(p.program);
    this.set(p, 'u_camera_pos', frame.eye);
    this.set(p, 'u_forward', [-frame.view[8], -frame.view[9], -frame.view[10]]);
    gl.enable(gl.DEPTH_TEST);
    if (cull) { gl.enable(gl.CULL_FACE); gl.cullFace(cull); }
    for (const o of objects) {
      this.setTransform(p, o.model, vp);
      gl.bindVertexArray(o.mesh.vao);
      gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
    }
    gl.disable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    gl.cullFace(gl.BACK);
  }

  // The object's nearest back faces (front faces culled): [position, normal] textures.
  drawBackfaces(p, o, frame, vp) {
    const [fbo, pos, nrm] = this.target('back', this.size[0], this.size[1], 2);
    this.drawBuffer(p, fbo, this.size, [o], frame, vp, this.gl.FRONT);
    return [pos, nrm];
  }

  // Screen-space edges (passes.draw_edges): the normal + depth pre-pass at EDGE_SUPERSAMPLE
  // times the size, then a full-screen pass blending each pixel's edge coverage.
  drawEdges(P, prm, frame, vp) {
    const gl = this.gl, [w, h] = this.size, ss = EDGE_SUPERSAMPLE;
    const [fbo, gnormal] = this.target('edges', w * ss, h * ss, 1);
    const v = frame.view;
    gl.useProgram(P.edgeBuf.program);
    this.set(P.edgeBuf, 'u_view_rot', [v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10]]);
    this.drawBuffer(P.edgeBuf, fbo, [w * ss, h * ss], frame.objects, frame, vp, null);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.frameFbo);
    gl.viewport(0, 0, w, h);
    const p = P.edges;
    gl.useProgram(p.program);
    this.texture(p, 'u_gnormal', gnormal);
    this.set(p, 'u_width', Math.max(1, roundHalfEven(prm.edges * ss)));
    this.set(p, 'u_ss', ss);
    this.set(p, 'u_depth_threshold', prm.edge_depth);
    this.set(p, 'u_normal_threshold', prm.edge_normal);
    this.set(p, 'u_color', prm.edge_color);
    this.set(p, 'u_ndc_to_eye', [1 / frame.proj[0], 1 / frame.proj[5]]);
    gl.enable(gl.BLEND);
    gl.blendFuncSeparate(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA, gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.disable(gl.BLEND);
  }

  // Exposure, tone map and sRGB of the resolved frame; a background colour goes under it in
  // display space, 'none' writes straight alpha (compose.display_pixels).
  drawDisplay(p, frame, source) {
    const gl = this.gl, bg = frame.background;
    gl.useProgram(p.program);
    this.texture(p, 'u_frame', source);
    this.set(p, 'u_exposure', frame.exposure);
    this.set(p, 'u_operator', TONEMAPS[frame.tonemap] ?? 2);
    this.set(p, 'u_background_mode', bg === 'env' ? 0 : bg === 'none' ? 2 : 1);
    this.set(p, 'u_background', Array.isArray(bg) ? bg.map((c) => Math.min(1, Math.max(0, c))) : [0, 0, 0]);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindVertexArray(null);
  }
}

// float -> IEEE half bits (round to nearest even), for small tables built in the page.
const f32 = new Float32Array(1), u32 = new Uint32Array(f32.buffer);
export function toHalf(values) {
  const out = new Uint16Array(values.length);
  values.forEach((v, i) => {
    f32[0] = v;
    const x = u32[0], sign = (x >>> 16) & 0x8000;
    let e = ((x >>> 23) & 0xff) - 127 + 15, m = x & 0x7fffff;
    if (e >= 31) { out[i] = sign | 0x7bff; return; }
    if (e <= 0) {
      if (e < -10) { out[i] = sign; return; }
      m |= 0x800000;
      const shift = 14 - e, half = m >>> shift, rest = m & ((1 << shift) - 1), mid = 1 << (shift - 1);
      out[i] = sign | (half + (rest > mid || (rest === mid && half & 1) ? 1 : 0));
      return;
    }
    let h = (e << 10) | (m >>> 13);
    const rest = m & 0x1fff;
    if (rest > 0x1000 || (rest === 0x1000 && h & 1)) h += 1;
    out[i] = sign | h;
  });
  return out;
}
