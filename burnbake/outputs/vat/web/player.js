// burnbake web player: plays a burnbake-vat/1 export with WebGL 2 and the GLSL decoder of
// shaders/. Everything it draws comes from the <script id="burnbake-data"> JSON of this page:
// NAME.json's metadata, the carriers' TEXCOORD_0/1 and indices, and the textures as half floats
// (each array zlib-deflated, then base64).
// URL hash: #frame=N opens paused at the cache frame N (the last exported frame at or below N),
// &size=WxH fixes the canvas in pixels, &aa=0 turns antialiasing off (one sample per pixel, as
// `burnbake preview` renders). window.burnbake.ready is true once a frame has been drawn;
// window.burnbake.error says why not.
"use strict";

const LOOK = {  // the preview's lights and tone map (burnbake/base/config.py PREVIEW_*)
  key: [1.25, 1.18, 1.05], sky: [0.26, 0.29, 0.35], bounce: [0.10, 0.09, 0.08],
  keyAzimuth: 40.0, keyElevation: 50.0, exposure: -0.75, background: [0.05, 0.055, 0.065],
};
const state = window.burnbake = {ready: false, error: null, frameIndex: 0, playing: true, frameCount: 0};

function fail(message) {
  state.error = message;
  const m = document.getElementById("message");
  m.textContent = message;
  m.style.display = "block";
}

function parseHash() {
  const out = {};
  for (const part of location.hash.replace(/^#/, "").split("&")) {
    const [k, v] = part.split("=");
    if (k) out[decodeURIComponent(k)] = decodeURIComponent(v || "");
  }
  return out;
}

// --- the page's arrays ---------------------------------------------------------------------
async function inflate(b64) {  // base64 of zlib-deflated bytes (player.py's _b64) -> ArrayBuffer
  const s = atob(b64);
  const packed = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) packed[i] = s.charCodeAt(i);
  const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Response(stream).arrayBuffer();
}

async function inflateAll(node) {  // every array field in place: base64 text -> ArrayBuffer
  for (const [k, v] of Object.entries(node)) {
    if (["data", "uv0", "uv1", "indices"].includes(k) && typeof v === "string") node[k] = await inflate(v);
    else if (v && typeof v === "object") await inflateAll(v);
  }
}

// --- WebGL objects ---------------------------------------------------------------------------
function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
  return s;
}

function program(gl, vertSource, fragSource) {  // {program, uniforms: {name: location}}
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, vertSource));
  gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, fragSource));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
  const uniforms = {};
  for (let i = 0; i < gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS); i++) {
    const name = gl.getActiveUniform(p, i).name;
    uniforms[name] = gl.getUniformLocation(p, name);
  }
  return {program: p, uniforms: uniforms};
}

// the page's storage of a texture (player.py TEXTURES) -> internal format, format, type, array
const FORMATS = {
  half: {1: ["R16F", "RED"], 2: ["RG16F", "RG"], 3: ["RGB16F", "RGB"], 4: ["RGBA16F", "RGBA"]},
  unorm8: {1: ["R8", "RED"], 2: ["RG8", "RG"], 3: ["RGB8", "RGB"], 4: ["RGBA8", "RGBA"]},
  srgb8: {3: ["SRGB8", "RGB"], 4: ["SRGB8_ALPHA8", "RGBA"]},
};

function texture(gl, t, fallback) {  // t: {width, height, channels, storage, data} or a 1x1 stand-in
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  if (t) {
    const [internal, format] = FORMATS[t.storage][t.channels];
    const half = t.storage === "half";
    const values = half ? new Uint16Array(t.data) : new Uint8Array(t.data);
    // each frame is stored as its difference from the one before; the typed array wraps as the
    // page's integers did
    for (let i = t.frame_values; i < values.length; i++) values[i] += values[i - t.frame_values];
    // rows in file order: texelFetch's row 0 is the image's top row, as the decoder expects
    gl.texImage2D(gl.TEXTURE_2D, 0, gl[internal], t.width, t.height, 0, gl[format],
                  half ? gl.HALF_FLOAT : gl.UNSIGNED_BYTE, values);
  } else {
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, 1, 1, 0, gl.RGBA, gl.FLOAT, new Float32Array(fallback));
  }
  for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
                        [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]])
    gl.texParameteri(gl.TEXTURE_2D, k, v);
  return tex;
}

function carrier(gl, c, withCorner) {  // a VAO: TEXCOORD_1 at location 0, TEXCOORD_0 at 1
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  const attrs = withCorner ? [[0, c.uv1], [1, c.uv0]] : [[0, c.uv1]];
  for (const [loc, buffer] of attrs) {
    gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(buffer), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, 2, gl.FLOAT, false, 0, 0);
  }
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, new Uint32Array(c.indices), gl.STATIC_DRAW);
  gl.bindVertexArray(null);
  return {vao: vao, count: c.index_count};
}

function layers(gl, data) {  // the mesh's and the pools' programs, carriers and textures
  const meta = data.meta;
  const out = {mesh: null, sprites: []};
  if (data.mesh) {
    const m = data.mesh;
    out.mesh = Object.assign(
      program(gl, data.shaders["burnbake_vat_mesh.vert"], data.shaders["burnbake_vat_mesh.frag"]),
      carrier(gl, m.carrier, false), {meta: meta.mesh, hasNormals: !!m.textures.normal});
    out.mesh.textures = [texture(gl, m.textures.position), texture(gl, m.textures.normal, [0.5, 0.5, 0, 1]),
                         texture(gl, m.textures.albedo, [0.5, 0.5, 0.5, 1]),
                         texture(gl, m.textures.emission, [0, 0, 0, 1])];
  }
  for (const pool of ["smoke", "fire"]) {
    if (!data[pool]) continue;
    const s = data[pool];
    const d = Object.assign(
      program(gl, data.shaders["burnbake_vat_sprite.vert"], data.shaders["burnbake_vat_sprite.frag"]),
      carrier(gl, s.carrier, true), {meta: meta[pool], additive: pool === "fire"});
    d.textures = [texture(gl, s.textures.position), texture(gl, s.textures.color, [1, 1, 1, 1])];
    out.sprites.push(d);
  }
  return out;
}

// --- the camera: NAME.json's (the preview's), orbited by dragging ------------------------------
const V = {
  sub: (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
  add: (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
  scale: (a, s) => [a[0] * s, a[1] * s, a[2] * s],
  dot: (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
  cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
  norm: (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; },
};

function rotate(v, axis, angle) {  // Rodrigues' rotation of v about the unit axis
  const c = Math.cos(angle), s = Math.sin(angle);
  return V.add(V.add(V.scale(v, c), V.scale(V.cross(axis, v), s)), V.scale(axis, V.dot(axis, v) * (1 - c)));
}

class Orbit {
  constructor(camera, worldUp) { this.cam = camera; this.worldUp = worldUp; this.reset(); }

  reset() {
    const offset = V.sub(this.cam.position, this.cam.target);
    this.distance = Math.hypot(offset[0], offset[1], offset[2]);
    this.dir = V.norm(offset);  // from the target to the eye
    this.yaw = 0; this.pitch = 0;
  }

  basis() {  // eye, right, up, forward: the preview's look_at
    const up = this.worldUp;
    let dir = rotate(this.dir, up, this.yaw);
    const tilted = rotate(dir, V.norm(V.cross(up, dir)), -this.pitch);
    if (Math.abs(V.dot(tilted, up)) < 0.995) dir = tilted;
    const eye = V.add(this.cam.target, V.scale(dir, this.distance));
    const f = V.norm(V.sub(this.cam.target, eye));
    let r = V.cross(f, this.cam.up);
    if (Math.hypot(r[0], r[1], r[2]) < 1e-9) r = V.cross(f, [this.cam.up[1], this.cam.up[2], this.cam.up[0]]);
    r = V.norm(r);
    return {eye: eye, right: r, up: V.cross(r, f), forward: f};
  }

  viewProjection(c, aspect) {  // column-major clip transform of the preview's pinhole camera
    const t = Math.tan(this.cam.vertical_fov_degrees * Math.PI / 360);
    const near = this.distance * 1e-3, far = this.distance * 1e3;
    const a = 1 / (t * aspect), b = 1 / t;
    const A = (far + near) / (far - near), B = -2 * far * near / (far - near);
    const rows = [  // camera space: right, up, forward (= +z, as the preview)
      [a * c.right[0], a * c.right[1], a * c.right[2], -a * V.dot(c.right, c.eye)],
      [b * c.up[0], b * c.up[1], b * c.up[2], -b * V.dot(c.up, c.eye)],
      [A * c.forward[0], A * c.forward[1], A * c.forward[2], -A * V.dot(c.forward, c.eye) + B],
      [c.forward[0], c.forward[1], c.forward[2], -V.dot(c.forward, c.eye)],
    ];
    const m = new Float32Array(16);
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) m[j * 4 + i] = rows[i][j];
    return m;
  }
}

function keyDirection(c, worldUp) {  // the preview's key_light: it turns with the camera
  let h = V.scale(V.sub(c.forward, V.scale(worldUp, V.dot(c.forward, worldUp))), -1);
  if (Math.hypot(h[0], h[1], h[2]) < 1e-9) h = V.scale(V.cross(c.right, worldUp), -1);
  h = V.norm(h);
  const right = V.cross(V.scale(h, -1), worldUp);
  const a = LOOK.keyAzimuth * Math.PI / 180, el = LOOK.keyElevation * Math.PI / 180;
  const hk = V.sub(V.scale(h, Math.cos(a)), V.scale(right, Math.sin(a)));
  return V.add(V.scale(hk, Math.cos(el)), V.scale(worldUp, Math.sin(el)));
}

function displayed(linear) {  // the preview's tone map of one linear value: exposure, ACES fit, sRGB
  const x = Math.max(linear * Math.pow(2, LOOK.exposure), 0);
  const v = Math.min(1, (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
  return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055;
}

// --- drawing -----------------------------------------------------------------------------------
class Renderer {
  constructor(gl, canvas, data, fixedSize) {
    this.gl = gl; this.canvas = canvas; this.meta = data.meta; this.fixedSize = fixedSize;
    this.layers = layers(gl, data);
    this.worldUp = data.meta.up_axis === "Z" ? [0, 0, 1] : [0, 1, 0];
    this.orbit = new Orbit(data.meta.camera, this.worldUp);
    this.clear = LOOK.background.map((v) => Math.round(255 * displayed(v)) / 255);
    this.identity = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
  }

  resize() {
    const dpr = this.fixedSize ? 1 : (window.devicePixelRatio || 1);
    const bar = document.getElementById("controls").offsetHeight;
    const w = this.fixedSize ? this.fixedSize[0] : Math.max(1, window.innerWidth);
    const h = this.fixedSize ? this.fixedSize[1] : Math.max(1, window.innerHeight - bar);
    this.canvas.style.width = w + "px"; this.canvas.style.height = h + "px";
    this.canvas.width = Math.round(w * dpr); this.canvas.height = Math.round(h * dpr);
  }

  common(d, f, vp) {  // what the mesh and the sprite programs share
    const gl = this.gl, u = d.uniforms;
    gl.useProgram(d.program);
    d.textures.forEach((tex, unit) => { gl.activeTexture(gl.TEXTURE0 + unit); gl.bindTexture(gl.TEXTURE_2D, tex); });
    gl.uniform3fv(u.u_bounds_min, d.meta.bounds_min);
    gl.uniform3fv(u.u_bounds_max, d.meta.bounds_max);
    gl.uniform1f(u.u_emission_scale, d.meta.emission_scale === undefined ? 1 : d.meta.emission_scale);
    gl.uniform1i(u.u_frame_count, this.meta.frame_count);
    gl.uniform1i(u.u_frame, f);  // the frame as a parameter: the page keeps the clock
    gl.uniform1f(u.u_time, 0);
    gl.uniform1f(u.u_fps, this.meta.fps);
    gl.uniformMatrix4fv(u.u_model, false, this.identity);
    gl.uniformMatrix4fv(u.u_view_proj, false, vp);
    gl.uniform1f(u.u_exposure_scale, Math.pow(2, LOOK.exposure));
    if (u.u_sky_color) gl.uniform3fv(u.u_sky_color, LOOK.sky);
  }

  drawMesh(d, f, vp, c) {
    const gl = this.gl, u = d.uniforms;
    gl.disable(gl.BLEND);
    gl.depthMask(true);
    this.common(d, f, vp);
    ["u_pos", "u_nrm", "u_col", "u_emi"].forEach((name, unit) => gl.uniform1i(u[name], unit));
    gl.uniform1i(u.u_has_normals, d.hasNormals ? 1 : 0);
    gl.uniform3fv(u.u_up, this.worldUp);
    gl.uniform3fv(u.u_eye, c.eye);
    gl.uniform3fv(u.u_key_direction, keyDirection(c, this.worldUp));
    gl.uniform3fv(u.u_key_color, LOOK.key);
    gl.uniform3fv(u.u_bounce_color, LOOK.bounce);
    gl.bindVertexArray(d.vao);
    gl.drawElements(gl.TRIANGLES, d.count, gl.UNSIGNED_INT, 0);
  }

  drawSprites(d, f, vp, c) {  // over the mesh, tested against its depth, writing none
    const gl = this.gl, u = d.uniforms;
    gl.enable(gl.BLEND);
    gl.depthMask(false);
    this.common(d, f, vp);
    gl.uniform1i(u.u_pos, 0); gl.uniform1i(u.u_col, 1);
    gl.uniform1f(u.u_size_max, d.meta.size_max);
    gl.uniform3fv(u.u_camera_right, c.right);
    gl.uniform3fv(u.u_camera_up, c.up);
    gl.uniform1i(u.u_additive, d.additive ? 1 : 0);
    if (d.additive) gl.blendFunc(gl.ONE, gl.ONE); else gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.bindVertexArray(d.vao);
    gl.drawElements(gl.TRIANGLES, d.count, gl.UNSIGNED_INT, 0);
  }

  draw(f) {
    const gl = this.gl;
    this.resize();
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(this.clear[0], this.clear[1], this.clear[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const c = this.orbit.basis();
    const vp = this.orbit.viewProjection(c, this.canvas.width / this.canvas.height);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);  // burnt shells open up: both sides show, as in the preview
    if (this.layers.mesh) this.drawMesh(this.layers.mesh, f, vp, c);
    for (const d of this.layers.sprites) this.drawSprites(d, f, vp, c);
    gl.bindVertexArray(null);
    gl.depthMask(true);
  }
}

// --- controls and the clock ----------------------------------------------------------------------
class Player {
  constructor(renderer, meta) {
    this.renderer = renderer; this.meta = meta;
    this.slider = document.getElementById("frame");
    this.button = document.getElementById("play");
    this.label = document.getElementById("label");
    this.slider.max = String(meta.frame_count - 1);
    this.clock = 0; this.last = null;
    this.drawn = 0; this.drawnSince = performance.now(); this.drawnRate = 0;
  }

  indexOfFrame(n) {  // the last exported frame at or below cache frame n
    let best = 0;
    this.meta.frames.forEach((frame, i) => { if (frame <= n) best = i; });
    return best;
  }

  updateLabel() {
    const i = state.frameIndex, F = this.meta.frame_count;
    this.label.textContent = `frame ${this.meta.frames[i]} (${i + 1}/${F}) · ${this.meta.fps.toFixed(2)} fps` +
      (state.playing ? ` · drawing at ${this.drawnRate.toFixed(0)} fps` : " · paused");
  }

  show(i) {
    state.frameIndex = i;
    this.slider.value = String(i);
    this.updateLabel();
    this.renderer.draw(i);
    this.drawn++;
  }

  redraw() { if (!state.playing) this.show(state.frameIndex); }

  setPlaying(on) {
    state.playing = on;
    this.button.textContent = on ? "Pause" : "Play";
    if (on) { this.clock = state.frameIndex / this.meta.fps; this.last = null; }
    this.updateLabel();
  }

  applyHash() {
    const h = parseHash();
    if (h.frame !== undefined && h.frame !== "" && !isNaN(Number(h.frame))) {
      this.setPlaying(false);
      this.show(this.indexOfFrame(Number(h.frame)));
    }
  }

  tick(now) {
    if (state.playing) {
      if (this.last !== null) this.clock += (now - this.last) / 1000;
      this.last = now;
      this.show(Math.floor(this.clock * this.meta.fps) % this.meta.frame_count);  // the export loops
    }
    if (now - this.drawnSince > 500) {
      this.drawnRate = this.drawn * 1000 / (now - this.drawnSince);
      this.drawn = 0; this.drawnSince = now;
    }
    requestAnimationFrame((t) => this.tick(t));
  }

  listen(canvas) {
    const orbit = this.renderer.orbit;
    this.button.addEventListener("click", () => this.setPlaying(!state.playing));
    this.slider.addEventListener("input", () => { this.setPlaying(false); this.show(Number(this.slider.value)); });
    window.addEventListener("keydown", (e) => {
      if (e.key === " ") { e.preventDefault(); this.setPlaying(!state.playing); }
    });
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      orbit.yaw -= (e.clientX - drag[0]) * 0.01;
      orbit.pitch = Math.max(-1.5, Math.min(1.5, orbit.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      this.redraw();
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      orbit.distance *= Math.exp(e.deltaY * 0.001);
      this.redraw();
    }, {passive: false});
    canvas.addEventListener("dblclick", () => { orbit.reset(); this.redraw(); });
    window.addEventListener("resize", () => this.redraw());
    window.addEventListener("hashchange", () => this.applyHash());
  }
}

async function main() {
  const data = JSON.parse(document.getElementById("burnbake-data").textContent);
  state.frameCount = data.meta.frame_count;
  const hash = parseHash();
  const canvas = document.getElementById("view");
  const fixedSize = hash.size && /^\d+x\d+$/.test(hash.size) ? hash.size.split("x").map(Number) : null;
  const gl = canvas.getContext("webgl2", {antialias: hash.aa !== "0", preserveDrawingBuffer: true, alpha: false});
  if (!gl) { fail("This page needs WebGL 2, which this browser does not offer."); return; }
  await inflateAll(data);
  let renderer;
  try {
    renderer = new Renderer(gl, canvas, data, fixedSize);
  } catch (e) {
    fail("The player could not start WebGL: " + e.message);
    return;
  }
  document.body.style.background = `rgb(${renderer.clear.map((v) => Math.round(v * 255)).join(",")})`;
  const player = new Player(renderer, data.meta);
  player.listen(canvas);
  player.setPlaying(hash.frame === undefined);
  player.applyHash();
  if (!state.playing) player.show(state.frameIndex);
  gl.finish();
  state.ready = true;
  requestAnimationFrame((t) => player.tick(t));
}

main().catch((e) => fail("The player stopped: " + (e && e.stack || e)));
