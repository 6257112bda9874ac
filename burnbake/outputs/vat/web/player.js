// burnbake web player: plays a burnbake-vat/1 export with WebGL 2 and the GLSL decoder of
// shaders/. Everything it draws comes from the <script id="burnbake-data"> JSON of this page:
// NAME.json's metadata, the carriers' TEXCOORD_0/1 and indices, and the textures as half floats.
// URL hash: #frame=N opens paused at the cache frame N (the nearest exported frame at or below),
// &size=WxH fixes the canvas in pixels, &aa=0 turns off antialiasing (one sample per pixel, as
// `burnbake preview` renders). window.burnbake.ready is true once a frame has been drawn.
"use strict";
(async function () {
  const LOOK = {  // the preview's lights (burnbake/config.py PREVIEW_*)
    key: [1.25, 1.18, 1.05], sky: [0.26, 0.29, 0.35], bounce: [0.10, 0.09, 0.08],
    keyAzimuth: 40.0, keyElevation: 50.0, exposure: -0.75, background: [0.05, 0.055, 0.065],
  };
  const state = window.burnbake = {ready: false, error: null, frameIndex: 0, playing: true, frameCount: 0};
  const data = JSON.parse(document.getElementById("burnbake-data").textContent);
  const meta = data.meta;
  const frames = meta.frames;
  const F = meta.frame_count;
  state.frameCount = F;

  function fail(message) {
    state.error = message;
    document.getElementById("message").textContent = message;
    document.getElementById("message").style.display = "block";
  }

  // --- the URL hash ------------------------------------------------------------------------
  function parseHash() {
    const out = {};
    for (const part of location.hash.replace(/^#/, "").split("&")) {
      const [k, v] = part.split("=");
      if (k) out[decodeURIComponent(k)] = decodeURIComponent(v || "");
    }
    return out;
  }
  const hash = parseHash();
  function indexOfFrame(n) {  // the last exported frame at or below cache frame n
    let best = 0;
    for (let i = 0; i < F; i++) if (frames[i] <= n) best = i;
    return best;
  }

  // --- WebGL -------------------------------------------------------------------------------
  const canvas = document.getElementById("view");
  let fixedSize = null;
  if (hash.size && /^\d+x\d+$/.test(hash.size)) fixedSize = hash.size.split("x").map(Number);
  const gl = canvas.getContext("webgl2", {antialias: hash.aa !== "0", preserveDrawingBuffer: true,
                                          alpha: false});
  if (!gl) { fail("This page needs WebGL 2, which this browser does not offer."); return; }

  function compile(type, source) {
    const s = gl.createShader(type);
    gl.shaderSource(s, source);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }
  function program(vertName, fragName) {
    const p = gl.createProgram();
    gl.attachShader(p, compile(gl.VERTEX_SHADER, data.shaders[vertName]));
    gl.attachShader(p, compile(gl.FRAGMENT_SHADER, data.shaders[fragName]));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const uniforms = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const name = gl.getActiveUniform(p, i).name;
      uniforms[name] = gl.getUniformLocation(p, name);
    }
    return {program: p, uniforms: uniforms};
  }

  async function inflate(b64) {  // base64 of zlib-deflated bytes (player.py's _b64)
    const s = atob(b64);
    const packed = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) packed[i] = s.charCodeAt(i);
    const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer();
  }
  // every array of the page, inflated once before WebGL starts (keyed by its base64 text)
  const arrays = new Map();
  async function inflateAll(node) {
    if (typeof node === "string") return;
    for (const [k, v] of Object.entries(node)) {
      if (["data", "uv0", "uv1", "indices"].includes(k) && typeof v === "string") arrays.set(v, await inflate(v));
      else if (v && typeof v === "object") await inflateAll(v);
    }
  }
  const bytes = (b64) => arrays.get(b64);
  const FORMATS = {1: ["R16F", "RED"], 2: ["RG16F", "RG"], 3: ["RGB16F", "RGB"], 4: ["RGBA16F", "RGBA"]};
  function texture(t, fallback) {  // t: {width, height, channels, data: base64 float16}
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    if (t) {
      const [internal, format] = FORMATS[t.channels];
      // rows in file order: texelFetch's row 0 is the image's top row, as the decoder expects
      gl.texImage2D(gl.TEXTURE_2D, 0, gl[internal], t.width, t.height, 0, gl[format],
                    gl.HALF_FLOAT, new Uint16Array(bytes(t.data)));
    } else {
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, 1, 1, 0, gl.RGBA, gl.FLOAT,
                    new Float32Array(fallback));
    }
    for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
                          [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]])
      gl.texParameteri(gl.TEXTURE_2D, k, v);
    return tex;
  }
  function carrier(c, withCorner) {  // a VAO of TEXCOORD_1 (location 0), TEXCOORD_0 (1), indices
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const attrs = [[0, c.uv1]];
    if (withCorner) attrs.push([1, c.uv0]);
    for (const [loc, b64] of attrs) {
      const buf = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(bytes(b64)), gl.STATIC_DRAW);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, 2, gl.FLOAT, false, 0, 0);
    }
    const ibuf = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibuf);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, new Uint32Array(bytes(c.indices)), gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    return {vao: vao, count: c.index_count};
  }

  let meshDraw = null, spriteDraws = [];
  try {
    await inflateAll({mesh: data.mesh, fire: data.fire, smoke: data.smoke});
    if (data.mesh) {
      const m = data.mesh;
      meshDraw = Object.assign(program("burnbake_vat_mesh.vert", "burnbake_vat_mesh.frag"),
                               carrier(m.carrier, false), {meta: meta.mesh, hasNormals: !!m.textures.normal});
      meshDraw.textures = [texture(m.textures.position), texture(m.textures.normal, [0.5, 0.5, 0, 1]),
                           texture(m.textures.albedo, [0.5, 0.5, 0.5, 1]),
                           texture(m.textures.emission, [0, 0, 0, 1])];
    }
    for (const pool of ["smoke", "fire"]) {
      if (!data[pool]) continue;
      const s = data[pool];
      const d = Object.assign(program("burnbake_vat_sprite.vert", "burnbake_vat_sprite.frag"),
                              carrier(s.carrier, true), {meta: meta[pool], additive: pool === "fire"});
      d.textures = [texture(s.textures.position), texture(s.textures.color, [1, 1, 1, 1])];
      spriteDraws.push(d);
    }
  } catch (e) {
    fail("The player could not start WebGL: " + e.message);
    return;
  }

  // --- the camera: NAME.json's (the preview's), orbited by dragging -------------------------
  const V = {
    sub: (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
    add: (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
    scale: (a, s) => [a[0] * s, a[1] * s, a[2] * s],
    dot: (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
    cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
    norm: (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; },
  };
  const cam0 = meta.camera;
  const worldUp = meta.up_axis === "Z" ? [0, 0, 1] : [0, 1, 0];
  const view = {};
  function resetView() {
    const offset = V.sub(cam0.position, cam0.target);
    view.distance = Math.hypot(offset[0], offset[1], offset[2]);
    view.dir = V.norm(offset);  // from the target to the eye
    view.yaw = 0; view.pitch = 0;
  }
  resetView();
  function rotate(v, axis, angle) {  // Rodrigues
    const c = Math.cos(angle), s = Math.sin(angle);
    return V.add(V.add(V.scale(v, c), V.scale(V.cross(axis, v), s)),
                 V.scale(axis, V.dot(axis, v) * (1 - c)));
  }
  function camera() {  // eye, right, up, forward of the current view (preview's look_at)
    let dir = rotate(view.dir, worldUp, view.yaw);
    const side = V.norm(V.cross(worldUp, dir));
    const tilted = rotate(dir, side, -view.pitch);
    if (Math.abs(V.dot(tilted, worldUp)) < 0.995) dir = tilted;
    const eye = V.add(cam0.target, V.scale(dir, view.distance));
    const f = V.norm(V.sub(cam0.target, eye));
    let r = V.cross(f, cam0.up);
    if (Math.hypot(r[0], r[1], r[2]) < 1e-9) r = V.cross(f, [cam0.up[1], cam0.up[2], cam0.up[0]]);
    r = V.norm(r);
    return {eye: eye, right: r, up: V.cross(r, f), forward: f};
  }
  function viewProjection(c, aspect) {  // column-major: OpenGL's clip space of the preview's camera
    const t = Math.tan(cam0.vertical_fov_degrees * Math.PI / 360);
    const near = view.distance * 1e-3, far = view.distance * 1e3;
    const a = 1 / (t * aspect), b = 1 / t;
    const A = (far + near) / (far - near), B = -2 * far * near / (far - near);
    const rows = [  // clip = P * [right; up; forward] (camera forward = +z, as the preview)
      [a * c.right[0], a * c.right[1], a * c.right[2], -a * V.dot(c.right, c.eye)],
      [b * c.up[0], b * c.up[1], b * c.up[2], -b * V.dot(c.up, c.eye)],
      [A * c.forward[0], A * c.forward[1], A * c.forward[2], -A * V.dot(c.forward, c.eye) + B],
      [c.forward[0], c.forward[1], c.forward[2], -V.dot(c.forward, c.eye)],
    ];
    const m = new Float32Array(16);
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) m[j * 4 + i] = rows[i][j];
    return m;
  }
  function keyDirection(c) {  // the preview's key_light: turns with the camera
    let h = V.scale(V.sub(c.forward, V.scale(worldUp, V.dot(c.forward, worldUp))), -1);
    if (Math.hypot(h[0], h[1], h[2]) < 1e-9) h = V.scale(V.cross(c.right, worldUp), -1);
    h = V.norm(h);
    const right = V.cross(V.scale(h, -1), worldUp);
    const a = LOOK.keyAzimuth * Math.PI / 180, el = LOOK.keyElevation * Math.PI / 180;
    const hk = V.sub(V.scale(h, Math.cos(a)), V.scale(right, Math.sin(a)));
    return V.add(V.scale(hk, Math.cos(el)), V.scale(worldUp, Math.sin(el)));
  }
  function filmic(x) {
    x = Math.max(x, 0);
    return Math.min(1, (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
  }
  function srgb(v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055; }
  const exposureScale = Math.pow(2, LOOK.exposure);
  const clear = LOOK.background.map((v) => Math.round(255 * srgb(filmic(v * exposureScale))) / 255);
  document.body.style.background = `rgb(${clear.map((v) => Math.round(v * 255)).join(",")})`;

  // --- drawing -------------------------------------------------------------------------------
  const identity = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
  function common(d, f, vp) {
    const u = d.uniforms;
    gl.useProgram(d.program);
    d.textures.forEach((tex, unit) => { gl.activeTexture(gl.TEXTURE0 + unit); gl.bindTexture(gl.TEXTURE_2D, tex); });
    gl.uniform3fv(u.u_bounds_min, d.meta.bounds_min);
    gl.uniform3fv(u.u_bounds_max, d.meta.bounds_max);
    gl.uniform1f(u.u_emission_scale, d.meta.emission_scale === undefined ? 1 : d.meta.emission_scale);
    gl.uniform1i(u.u_frame_count, F);
    gl.uniform1i(u.u_frame, f);  // the frame as a parameter: the page keeps the clock
    gl.uniform1f(u.u_time, 0);
    gl.uniform1f(u.u_fps, meta.fps);
    gl.uniformMatrix4fv(u.u_model, false, identity);
    gl.uniformMatrix4fv(u.u_view_proj, false, vp);
    gl.uniform1f(u.u_exposure_scale, exposureScale);
    if (u.u_sky_color) gl.uniform3fv(u.u_sky_color, LOOK.sky);
  }
  function resize() {
    const dpr = fixedSize ? 1 : (window.devicePixelRatio || 1);
    const bar = document.getElementById("controls").offsetHeight;
    const w = fixedSize ? fixedSize[0] : Math.max(1, window.innerWidth);
    const h = fixedSize ? fixedSize[1] : Math.max(1, window.innerHeight - bar);
    canvas.style.width = w + "px"; canvas.style.height = h + "px";
    canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
  }
  function draw(f) {
    resize();
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(clear[0], clear[1], clear[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const c = camera();
    const vp = viewProjection(c, canvas.width / canvas.height);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);  // burnt shells open up: both sides show, as in the preview
    if (meshDraw) {
      gl.disable(gl.BLEND);
      gl.depthMask(true);
      common(meshDraw, f, vp);
      const u = meshDraw.uniforms;
      ["u_pos", "u_nrm", "u_col", "u_emi"].forEach((name, unit) => gl.uniform1i(u[name], unit));
      gl.uniform1i(u.u_has_normals, meshDraw.hasNormals ? 1 : 0);
      gl.uniform3fv(u.u_up, worldUp);
      gl.uniform3fv(u.u_eye, c.eye);
      gl.uniform3fv(u.u_key_direction, keyDirection(c));
      gl.uniform3fv(u.u_key_color, LOOK.key);
      gl.uniform3fv(u.u_bounce_color, LOOK.bounce);
      gl.bindVertexArray(meshDraw.vao);
      gl.drawElements(gl.TRIANGLES, meshDraw.count, gl.UNSIGNED_INT, 0);
    }
    gl.enable(gl.BLEND);
    gl.depthMask(false);
    for (const d of spriteDraws) {
      common(d, f, vp);
      const u = d.uniforms;
      gl.uniform1i(u.u_pos, 0); gl.uniform1i(u.u_col, 1);
      gl.uniform1f(u.u_size_max, d.meta.size_max);
      gl.uniform3fv(u.u_camera_right, c.right);
      gl.uniform3fv(u.u_camera_up, c.up);
      gl.uniform1i(u.u_additive, d.additive ? 1 : 0);
      if (d.additive) gl.blendFunc(gl.ONE, gl.ONE); else gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
      gl.bindVertexArray(d.vao);
      gl.drawElements(gl.TRIANGLES, d.count, gl.UNSIGNED_INT, 0);
    }
    gl.bindVertexArray(null);
    gl.depthMask(true);
  }

  // --- controls and the clock ----------------------------------------------------------------
  const slider = document.getElementById("frame");
  const play = document.getElementById("play");
  const label = document.getElementById("label");
  slider.max = String(F - 1);
  let clock = 0, last = null, drawnFrames = 0, drawnSince = performance.now(), drawnRate = 0;
  function updateLabel() {
    const i = state.frameIndex;
    label.textContent = `frame ${frames[i]} (${i + 1}/${F}) · ${meta.fps.toFixed(2)} fps` +
      (state.playing ? ` · drawing at ${drawnRate.toFixed(0)} fps` : " · paused");
  }
  function show(i) {
    state.frameIndex = i;
    slider.value = String(i);
    updateLabel();
    draw(i);
    drawnFrames++;
  }
  function setPlaying(on) {
    state.playing = on;
    play.textContent = on ? "Pause" : "Play";
    updateLabel();
    if (on) { clock = state.frameIndex / meta.fps; last = null; }
  }
  play.addEventListener("click", () => setPlaying(!state.playing));
  slider.addEventListener("input", () => { setPlaying(false); show(Number(slider.value)); });
  window.addEventListener("keydown", (e) => { if (e.key === " ") { e.preventDefault(); setPlaying(!state.playing); } });
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener("pointerup", () => { drag = null; });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    view.yaw -= (e.clientX - drag[0]) * 0.01;
    view.pitch = Math.max(-1.5, Math.min(1.5, view.pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
    if (!state.playing) show(state.frameIndex);
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    view.distance *= Math.exp(e.deltaY * 0.001);
    if (!state.playing) show(state.frameIndex);
  }, {passive: false});
  canvas.addEventListener("dblclick", () => { resetView(); if (!state.playing) show(state.frameIndex); });
  window.addEventListener("resize", () => { if (!state.playing) show(state.frameIndex); });

  function tick(now) {
    if (state.playing) {
      if (last !== null) clock += (now - last) / 1000;
      last = now;
      show(Math.floor(clock * meta.fps) % F);  // the export loops
    }
    if (now - drawnSince > 500) {
      drawnRate = drawnFrames * 1000 / (now - drawnSince);
      drawnFrames = 0; drawnSince = now;
    }
    requestAnimationFrame(tick);
  }
  function applyHash() {
    const h = parseHash();
    if (h.frame !== undefined && h.frame !== "" && !isNaN(Number(h.frame))) {
      setPlaying(false);
      show(indexOfFrame(Number(h.frame)));
    }
  }
  window.addEventListener("hashchange", applyHash);
  setPlaying(hash.frame === undefined);
  applyHash();
  if (!state.playing) show(state.frameIndex);
  gl.finish();
  state.ready = true;
  requestAnimationFrame(tick);
})().catch((e) => {  // whatever went wrong, the page says so (and tests see it)
  window.burnbake.error = String(e && e.stack || e);
  const m = document.getElementById("message");
  m.textContent = "The player stopped: " + e;
  m.style.display = "block";
});
