// The WebGL2 twin of envshade.render.gl.Renderer: the same programs, the same passes in the
// same order (objects, hull outlines, sky at the far plane, screen-space edges), drawn into a
// multisampled float framebuffer, resolved, then tone-mapped by display.frag.glsl.

import * as M from './camera.js';
import { program } from './glsl.js';

function resolveTex(handle, env, obj) {
  const [kind, what, k] = handle.split(':');
  if (kind === 'ramp') return obj.rampTextures[Number(what)];
  if (kind === 'lut') return env.lut;
  if (what === 'specular') return env.specular[Number(k)];
  return env[what]; // env:cube, env:irradiance
}
const TONEMAPS = { clamp: 0, reinhard: 1, aces: 2 };

export class Renderer {
  constructor(canvas) {
    const gl = canvas.getContext('webgl2', {
      antialias: false, alpha: false, depth: false, preserveDrawingBuffer: true,
      premultipliedAlpha: false,
    });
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
    [this.edgeFbo, this.edgeTex] = this.floatTarget(w, h, true);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  floatTarget(w, h, depth) {
    const gl = this.gl;
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, w, h);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    if (depth) {
      const r = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, r);
      gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
      gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, r);
    }
    this.check('float target');
    return [fbo, tex];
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
  bindMaterial(p, obj, env) {
    const gl = this.gl;
    // The environment's frame and gain of the renderer's newer shaders, where present.
    this.set(p, 'u_env_rotation', [1, 0, 0, 0, 1, 0, 0, 0, 1]);
    this.set(p, 'u_env_intensity', 1);
    for (const op of obj.binding.ops) {
      if (op.op === 'set') this.set(p, op.name, obj.turned[op.name] || op.value);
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

  setTransform(p, model, vp) {
    this.set(p, 'u_model', model);
    this.set(p, 'u_normal_matrix', M.normalMatrix(model));
    this.set(p, 'u_view_proj', vp);
  }

  // One frame. frame: {objects, env, eye, view, proj, background: 'env' | [r,g,b],
  // exposure, tonemap}; every object {mesh, model, shader, params, inputs}.
  async draw(frame) {
    const gl = this.gl, [w, h] = this.size;
    const edgeObj = frame.objects.find((o) => o.params.edges > 0);
    const hull = frame.objects.filter((o) => o.params.outline > 0);
    const progs = {};
    const [, hullP, skyP, edgeBufP, edgesP, displayP] = await Promise.all([
      Promise.all(frame.objects.map(async (o) => { progs[o.shader] = await this.prog('mesh', o.shader); })),
      hull.length ? this.prog('outline', 'outline') : null,
      frame.background === 'env' ? this.prog('fullscreen', 'skybox') : null,
      edgeObj ? this.prog('mesh', 'edgebuf') : null,
      edgeObj ? this.prog('fullscreen', 'edges') : null,
      this.prog('fullscreen', 'display'),
    ]);
    const vp = M.mul(frame.proj, frame.view);
    gl.viewport(0, 0, w, h);
    gl.frontFace(gl.CCW);
    if (edgeObj) this.drawEdgeBuffer(edgeBufP, frame, vp);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    const bg = frame.background === 'env' ? [0, 0, 0] : frame.background;
    gl.clearColor(bg[0], bg[1], bg[2], 1);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    for (const o of frame.objects) {
      const p = progs[o.shader];
      gl.useProgram(p.program);
      this.setTransform(p, o.model, vp);
      this.set(p, 'u_camera_pos', frame.eye);
      this.bindMaterial(p, o, frame.env);
      gl.bindVertexArray(o.mesh.vao);
      gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
    }
    if (hull.length) {
      gl.useProgram(hullP.program);
      gl.enable(gl.CULL_FACE);
      gl.cullFace(gl.FRONT);
      for (const o of hull) {
        this.setTransform(hullP, o.model, vp);
        this.set(hullP, 'u_viewport', [w, h]);
        this.set(hullP, 'u_width', o.params.outline);
        this.set(hullP, 'u_color', o.params.outline_color);
        gl.bindVertexArray(o.mesh.vao);
        gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
      }
      gl.cullFace(gl.BACK);
      gl.disable(gl.CULL_FACE);
    }
    if (frame.background === 'env') this.drawSky(skyP, frame);
    gl.disable(gl.DEPTH_TEST);
    if (edgeObj) this.drawEdges(edgesP, edgeObj.params);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, this.fbo);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, this.resolveFbo);
    gl.blitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.useProgram(displayP.program);
    this.texture(displayP, 'u_frame', this.resolved);
    this.set(displayP, 'u_exposure', frame.exposure);
    this.set(displayP, 'u_operator', TONEMAPS[frame.tonemap] ?? 2);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindVertexArray(null);
  }

  drawSky(p, frame) {
    const gl = this.gl;
    const rot = [...frame.view];
    rot[3] = rot[7] = rot[11] = 0;
    gl.useProgram(p.program);
    this.texture(p, 'u_env', frame.env.cube);
    this.set(p, 'u_inv_view_proj_rot', M.invert(M.mul(frame.proj, rot)));
    this.set(p, 'u_env_rotation', [1, 0, 0, 0, 1, 0, 0, 0, 1]);
    this.set(p, 'u_env_intensity', 1);
    gl.depthFunc(gl.LEQUAL);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.depthFunc(gl.LESS);
  }

  drawEdgeBuffer(p, frame, vp) {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.edgeFbo);
    gl.clearColor(0, 0, 0, 0);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.useProgram(p.program);
    this.set(p, 'u_camera_pos', frame.eye);
    this.set(p, 'u_forward', [-frame.view[8], -frame.view[9], -frame.view[10]]);
    gl.enable(gl.DEPTH_TEST);
    for (const o of frame.objects) {
      this.setTransform(p, o.model, vp);
      gl.bindVertexArray(o.mesh.vao);
      gl.drawElements(gl.TRIANGLES, o.mesh.count, gl.UNSIGNED_INT, 0);
    }
    gl.disable(gl.DEPTH_TEST);
  }

  drawEdges(p, prm) {
    const gl = this.gl;
    gl.useProgram(p.program);
    this.texture(p, 'u_gnormal', this.edgeTex);
    this.set(p, 'u_width', Math.round(prm.edges));
    this.set(p, 'u_depth_threshold', prm.edge_depth);
    this.set(p, 'u_normal_threshold', prm.edge_normal);
    this.set(p, 'u_color', prm.edge_color);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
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
