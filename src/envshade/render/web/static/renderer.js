// The WebGL2 twin of envshade.render.gl.Renderer: the same programs, the same passes in the
// same order (objects, hull outlines, sky at the far plane, screen-space edges), drawn into a
// multisampled float framebuffer, resolved, then tone-mapped by display.frag.glsl.

import * as M from './camera.js';
import { program } from './glsl.js';

const UNITS = { env: 0, irradiance: 1, spec0: 2, spec1: 3, lut: 4, ramp: 5, gnormal: 8, frame: 9 };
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

  // Set uniform NAME of program P when the compiler kept it (the renderer's _set).
  set(p, name, kind, value) {
    const loc = p.uniforms.get(name);
    if (loc === undefined || loc === null) return;
    const gl = this.gl;
    if (kind === 'i') gl.uniform1i(loc, value);
    else if (kind === 'f') gl.uniform1f(loc, value);
    else if (kind === 'v2') gl.uniform2fv(loc, value);
    else if (kind === 'v3') gl.uniform3fv(loc, value);
    else if (kind === 'm3') gl.uniformMatrix3fv(loc, true, value);
    else if (kind === 'm4') gl.uniformMatrix4fv(loc, true, value);
  }

  bindMaterial(p, obj, env) {
    const gl = this.gl, prm = obj.params, s = obj.shader, CUBE = gl.TEXTURE_CUBE_MAP;
    if (s === 'mirror' || s === 'glass') {
      this.bindTex(UNITS.env, CUBE, env.cube);
      this.set(p, 'u_env', 'i', UNITS.env);
      this.set(p, 'u_tint', 'v3', prm.tint);
      this.set(p, 'u_fresnel', 'f', prm.fresnel ?? 0);
      this.set(p, 'u_f0', 'f', prm.f0 ?? 0);
      this.set(p, 'u_ior', 'f', prm.ior ?? 1);
      this.set(p, 'u_dispersion', 'f', prm.dispersion ?? 0);
    } else if (s === 'diffuse') {
      this.bindTex(UNITS.irradiance, CUBE, env.irradiance);
      this.set(p, 'u_irradiance', 'i', UNITS.irradiance);
      this.set(p, 'u_albedo', 'v3', prm.albedo);
    } else if (s === 'sh') {
      this.set(p, 'u_sh', 'v3', obj.inputs.sh.flat());
      this.set(p, 'u_albedo', 'v3', prm.albedo);
    } else if (s === 'lights') {
      const { dirs, colors } = obj.inputs.lights;
      const block = new Float32Array(2 * 256 * 4);
      dirs.forEach((d, j) => block.set(d, 4 * j));
      colors.forEach((c, j) => block.set(c, 4 * (256 + j)));
      gl.bindBuffer(gl.UNIFORM_BUFFER, this.lightsUbo);
      gl.bufferSubData(gl.UNIFORM_BUFFER, 0, block);
      gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, this.lightsUbo);
      gl.uniformBlockBinding(p.program, gl.getUniformBlockIndex(p.program, 'Lights'), 0);
      this.set(p, 'u_n_lights', 'i', dirs.length);
      this.set(p, 'u_albedo', 'v3', prm.albedo);
    } else if (s === 'pbr') {
      const spec = env.specular;
      const lod = prm.roughness * (spec.length - 1);
      const l0 = Math.floor(lod), l1 = Math.min(l0 + 1, spec.length - 1);
      this.bindTex(UNITS.irradiance, CUBE, env.irradiance);
      this.bindTex(UNITS.spec0, CUBE, spec[l0]);
      this.bindTex(UNITS.spec1, CUBE, spec[l1]);
      this.bindTex(UNITS.lut, gl.TEXTURE_2D, env.lut);
      this.set(p, 'u_irradiance', 'i', UNITS.irradiance);
      this.set(p, 'u_spec0', 'i', UNITS.spec0);
      this.set(p, 'u_spec1', 'i', UNITS.spec1);
      this.set(p, 'u_spec_mix', 'f', lod - l0);
      this.set(p, 'u_lut', 'i', UNITS.lut);
      this.set(p, 'u_albedo', 'v3', prm.albedo);
      this.set(p, 'u_roughness', 'f', prm.roughness);
      this.set(p, 'u_metalness', 'f', prm.metalness);
    } else if (s === 'toon') {
      ['diffuse_ramp', 'specular_ramp', 'edge_ramp'].forEach((name, k) => {
        this.bindTex(UNITS.ramp + k, gl.TEXTURE_2D, obj.inputs.rampTextures[name]);
        this.set(p, `u_${name}`, 'i', UNITS.ramp + k);
      });
      this.set(p, 'u_light_dir', 'v3', obj.inputs.lightDir);
      this.set(p, 'u_shininess', 'f', prm.shininess);
    }
  }

  setTransform(p, model, vp) {
    this.set(p, 'u_model', 'm4', model);
    this.set(p, 'u_normal_matrix', 'm3', M.normalMatrix(model));
    this.set(p, 'u_view_proj', 'm4', vp);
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
      this.set(p, 'u_camera_pos', 'v3', frame.eye);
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
        this.set(hullP, 'u_viewport', 'v2', [w, h]);
        this.set(hullP, 'u_width', 'f', o.params.outline);
        this.set(hullP, 'u_color', 'v3', o.params.outline_color);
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
    this.bindTex(UNITS.frame, gl.TEXTURE_2D, this.resolved);
    this.set(displayP, 'u_frame', 'i', UNITS.frame);
    this.set(displayP, 'u_exposure', 'f', frame.exposure);
    this.set(displayP, 'u_operator', 'i', TONEMAPS[frame.tonemap] ?? 2);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindVertexArray(null);
  }

  drawSky(p, frame) {
    const gl = this.gl;
    const rot = [...frame.view];
    rot[3] = rot[7] = rot[11] = 0;
    gl.useProgram(p.program);
    this.bindTex(UNITS.env, gl.TEXTURE_CUBE_MAP, frame.env.cube);
    this.set(p, 'u_inv_view_proj_rot', 'm4', M.invert(M.mul(frame.proj, rot)));
    this.set(p, 'u_env', 'i', UNITS.env);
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
    this.set(p, 'u_camera_pos', 'v3', frame.eye);
    this.set(p, 'u_forward', 'v3', [-frame.view[8], -frame.view[9], -frame.view[10]]);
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
    this.bindTex(UNITS.gnormal, gl.TEXTURE_2D, this.edgeTex);
    this.set(p, 'u_gnormal', 'i', UNITS.gnormal);
    this.set(p, 'u_width', 'i', Math.round(prm.edges));
    this.set(p, 'u_depth_threshold', 'f', prm.edge_depth);
    this.set(p, 'u_normal_threshold', 'f', prm.edge_normal);
    this.set(p, 'u_color', 'v3', prm.edge_color);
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
