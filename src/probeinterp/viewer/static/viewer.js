// The comparison viewer: plain JS and WebGL 2, no library, no network. The data come as scripts
// (assets/manifest.js, then each scene's hdr.js when it is first shown), so the page also works from file://.
"use strict";

const VIEWER = window.PROBE_VIEWER;
const LOOP_FPS = 12;
const ROUGH_MIP_HEIGHT = 8;  // the rough sphere reads the mip level this many pixels high
const EXPOSURE_RANGE = 8;  // stops either side of the scene's exposure
const state = { scene: null, point: null, showing: "a", yaw: 0, pitch: 0, loopFrame: 0, loopTimer: null };
const decoded = new Map();  // "scene/source/point" -> Promise of {width, height, rgb: Float32Array}
const $ = (id) => document.getElementById(id);

function srgb(linear) {
  const c = Math.min(Math.max(linear, 0), 1);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055;
}

function formatMetrics(scores) {
  return `MSE ${scores.mse.toFixed(1)} · FLIP ${scores.flip.toFixed(3)} · LPIPS ${scores.lpips.toFixed(3)} · ` +
    `sharpness ${scores.sharpness.toFixed(2)}`;
}

function pointOf(name) {
  return state.scene.points.find((p) => p.name === name);
}

// ---- HDR maps: planar greyscale RGBE PNGs (probeinterp/viewer/rgbe.py) in data URLs ----

function loadHdrScript(scene) {
  const maps = window.PROBE_VIEWER_HDR && window.PROBE_VIEWER_HDR[scene.name];
  if (maps) return Promise.resolve(maps);
  return new Promise((resolve, reject) => {
    const script = document.createElement("script");
    script.src = `${scene.base}/hdr.js`;
    script.onload = () => resolve(window.PROBE_VIEWER_HDR[scene.name]);
    script.onerror = () => reject(new Error(`cannot load ${script.src}`));
    document.head.appendChild(script);
  });
}

function decodeRgbe(image) {
  const width = image.width, height = image.height / 4;
  const canvas = document.createElement("canvas");
  canvas.width = image.width;
  canvas.height = image.height;
  const context = canvas.getContext("2d", { willReadFrequently: true });
  context.drawImage(image, 0, 0);
  const grey = context.getImageData(0, 0, image.width, image.height).data;  // RGBA, R = the grey value
  const plane = width * height;
  const rgb = new Float32Array(plane * 3);
  for (let i = 0; i < plane; i++) {
    const exponent = grey[4 * (3 * plane + i)];
    if (exponent === 0) continue;
    const scale = Math.pow(2, exponent - 128) / 256;
    for (let c = 0; c < 3; c++) rgb[3 * i + c] = (grey[4 * (c * plane + i)] + 0.5) * scale;
  }
  return { width, height, rgb };
}

function hdrMap(scene, source, point) {
  const key = `${scene.name}/${source}/${point}`;
  if (!decoded.has(key)) {
    decoded.set(key, loadHdrScript(scene).then((maps) => new Promise((resolve, reject) => {
      const image = new Image();
      image.onload = () => resolve(decodeRgbe(image));
      image.onerror = () => reject(new Error(`cannot decode the HDR map ${key}`));
      image.src = maps[source][point];
    })));
  }
  return decoded.get(key);
}

// ---- the ROI from above: x to the right, z downwards ----

function svgElement(tag, attributes, parent) {
  const element = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const [name, value] of Object.entries(attributes)) element.setAttribute(name, value);
  parent.appendChild(element);
  return element;
}

function drawMap(scene) {
  const svg = $("roi");
  svg.replaceChildren();
  const xs = [], zs = [];
  for (const polygon of scene.roi) for (const [x, z] of polygon) { xs.push(x); zs.push(z); }
  for (const p of [...scene.probes, ...scene.points]) { xs.push(p.x); zs.push(p.z); }
  const [x0, x1, z0, z1] = [Math.min(...xs), Math.max(...xs), Math.min(...zs), Math.max(...zs)];
  const margin = 0.06 * Math.max(x1 - x0, z1 - z0);
  const size = Math.max(x1 - x0, z1 - z0) + 2 * margin;
  svg.setAttribute("viewBox", `${x0 - margin} ${z0 - margin} ${size} ${size}`);
  const unit = size / 100;  // marks keep their size on screen whatever the scene's extent
  for (const polygon of scene.roi) {
    svgElement("polygon", { class: "roi", points: polygon.map((p) => p.join(",")).join(" ") }, svg);
  }
  for (const [i, j] of scene.edges) {
    const a = scene.probes[i], b = scene.probes[j];
    svgElement("line", { class: "edge", x1: a.x, y1: a.z, x2: b.x, y2: b.z }, svg);
  }
  for (const probe of scene.probes) {
    const mark = svgElement("rect", { class: "probe", x: probe.x - unit, y: probe.z - unit, width: 2 * unit,
                                      height: 2 * unit }, svg);
    svgElement("title", {}, mark).textContent = probe.id + ("y" in probe ? ` (y ${probe.y})` : "");
  }
  for (const point of scene.points) {
    const mark = svgElement("circle", { class: `point ${point.kind}`, "data-point": point.name, cx: point.x,
                                        cy: point.z, r: (point.kind === "evaluation" ? 2 : 1.5) * unit }, svg);
    svgElement("title", {}, mark).textContent = `${point.name} (${point.x.toFixed(1)}, ${point.y.toFixed(1)}, ` +
                                                `${point.z.toFixed(1)})`;
    mark.addEventListener("click", () => selectPoint(point.name));
    const label = svgElement("text", { x: point.x + 2 * unit, y: point.z - 2 * unit }, svg);
    label.style.fontSize = `${3.5 * unit}px`;
    label.textContent = point.name;
  }
  $("map-note").textContent = scene.dimension === 3
    ? "A volume: its tetrahedra's edges and every probe and point projected on x-z (hover for heights)."
    : "The probes' Delaunay triangles on the ROI's plane (x to the right, z downwards).";
}

// ---- panels: truth and every method at the selected point ----

function buildPanels(scene) {
  const panels = $("panels");
  panels.replaceChildren();
  for (const source of scene.sources) {
    const figure = document.createElement("figure");
    figure.className = "panel";
    figure.dataset.source = source;
    figure.innerHTML = `<figcaption>${source === "truth" ? "ground truth" : source}</figcaption>` +
      `<img class="ldr" alt="${source} map">` + (source === "truth" ? "" : `<img class="error" alt="${source} error">`) +
      `<div class="metrics"></div>`;
    panels.appendChild(figure);
  }
}

function updatePanels() {
  const scene = state.scene, point = pointOf(state.point);
  for (const figure of $("panels").children) {
    const source = figure.dataset.source;
    figure.querySelector(".ldr").src = `${scene.base}/ldr/${source}/${point.name}.jpg`;
    if (source === "truth") {
      figure.querySelector(".metrics").textContent = point.kind === "heldout" ? "held-out point" :
        (point.in_training_set ? "in the training set" : "outside the training set");
    } else {
      figure.querySelector(".error").src = `${scene.base}/error/${source}/${point.name}.jpg`;
      figure.querySelector(".metrics").textContent = formatMetrics(point.metrics[source]);
    }
  }
}

// ---- A/B view with exposure, and the spheres ----

function shownSource() {
  return $(state.showing === "a" ? "method-a" : "method-b").value;
}

function exposure() {
  return parseFloat($("exposure").value);
}

async function updateHdrViews() {
  const scene = state.scene, point = state.point, source = shownSource();
  const map = await hdrMap(scene, source, point);
  if (scene !== state.scene || point !== state.point || source !== shownSource()) return;  // superseded
  drawAb(map);
  sphere.draw(map, `${scene.name}/${source}/${point}`);
  const scores = source === "truth" ? null : pointOf(point).metrics[source];
  $("ab-caption").textContent = `Showing ${state.showing.toUpperCase()}: ${source} at ${point}` +
    (scores ? ` (${formatMetrics(scores)})` : "");
}

function drawAb(map) {
  const canvas = $("ab-canvas");
  canvas.width = map.width;
  canvas.height = map.height;
  const context = canvas.getContext("2d");
  const image = context.createImageData(map.width, map.height);
  const gain = Math.pow(2, exposure());
  for (let i = 0; i < map.width * map.height; i++) {
    for (let c = 0; c < 3; c++) image.data[4 * i + c] = Math.round(255 * srgb(map.rgb[3 * i + c] * gain));
    image.data[4 * i + 3] = 255;
  }
  context.putImageData(image, 0, 0);
}

const SPHERE_VERTEX = `#version 300 es
in vec2 corner;
void main() { gl_Position = vec4(corner, 0.0, 1.0); }`;

// camera space: x right, y up, looking along -z; `rotation` takes it to the world (row 0 of a map looks
// up, +y; longitude 0 looks along +z, +pi/2 along +x; as probeinterp.core.panorama)
const SPHERE_FRAGMENT = `#version 300 es
precision highp float;
uniform sampler2D envmap;
uniform mat3 rotation;
uniform vec2 origin;
uniform float size;
uniform float lod;
uniform float gain;
out vec4 color;
const float PI = 3.14159265358979;
vec3 srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
  vec2 p = ((gl_FragCoord.xy - origin) / size * 2.0 - 1.0) / 0.85;
  float r2 = dot(p, p);
  if (r2 >= 1.0) { color = vec4(0.12, 0.12, 0.14, 1.0); return; }
  vec3 normal = vec3(p, sqrt(1.0 - r2));
  vec3 d = rotation * reflect(vec3(0.0, 0.0, -1.0), normal);
  vec2 uv = vec2((PI - atan(d.x, d.z)) / (2.0 * PI), (PI / 2.0 - asin(clamp(d.y, -1.0, 1.0))) / PI);
  color = vec4(srgb(textureLod(envmap, uv, lod).rgb * gain), 1.0);
}`;

// box-filtered mip chain of an RGB map down to 1 pixel high, as RGBA float levels
function mipChain(map) {
  const levels = [];
  let width = map.width, height = map.height;
  let rgba = new Float32Array(width * height * 4);
  for (let i = 0; i < width * height; i++) {
    rgba.set(map.rgb.subarray(3 * i, 3 * i + 3), 4 * i);
    rgba[4 * i + 3] = 1;
  }
  levels.push({ width, height, rgba });
  while (height > 1) {
    const w = width >> 1, h = height >> 1, next = new Float32Array(w * h * 4);
    for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) for (let c = 0; c < 4; c++) {
      const at = (yy, xx) => rgba[4 * (yy * width + xx) + c];
      next[4 * (y * w + x) + c] = (at(2 * y, 2 * x) + at(2 * y, 2 * x + 1) + at(2 * y + 1, 2 * x) +
                                   at(2 * y + 1, 2 * x + 1)) / 4;
    }
    width = w; height = h; rgba = next;
    levels.push({ width, height, rgba });
  }
  return levels;
}

function rotationMatrix(yaw, pitch) {
  // column-major mat3: yaw about y, then pitch about x, applied to a camera that looks along +z with
  // -x to its right (the render loop's camera, evaluation/render_loop.py)
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const yawM = [[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]];
  const pitchM = [[1, 0, 0], [0, cp, sp], [0, -sp, cp]];
  const base = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]];
  const multiply = (a, b) => a.map((_, i) => [0, 1, 2].map((j) => [0, 1, 2].reduce((s, k) => s + a[i][k] * b[k][j], 0)));
  const m = multiply(multiply(yawM, pitchM), base);
  return new Float32Array([0, 1, 2].flatMap((j) => [0, 1, 2].map((i) => m[i][j])));
}

const sphere = {
  gl: null, program: null, texture: null, textureKey: null, levels: 0, map: null,

  init() {
    const canvas = $("sphere");
    const gl = canvas.getContext("webgl2", { preserveDrawingBuffer: true });
    if (!gl) {
      canvas.replaceWith(Object.assign(document.createElement("p"), { textContent: "This browser has no WebGL 2." }));
      return;
    }
    const compile = (type, source) => {
      const shader = gl.createShader(type);
      gl.shaderSource(shader, source);
      gl.compileShader(shader);
      if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
      return shader;
    };
    const program = gl.createProgram();
    gl.attachShader(program, compile(gl.VERTEX_SHADER, SPHERE_VERTEX));
    gl.attachShader(program, compile(gl.FRAGMENT_SHADER, SPHERE_FRAGMENT));
    gl.linkProgram(program);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
    gl.useProgram(program);
    gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
    const corner = gl.getAttribLocation(program, "corner");
    gl.enableVertexAttribArray(corner);
    gl.vertexAttribPointer(corner, 2, gl.FLOAT, false, 0, 0);
    this.texture = gl.createTexture();
    Object.assign(this, { gl, program });
    let drag = null;
    canvas.addEventListener("pointerdown", (event) => { drag = [event.clientX, event.clientY]; });
    window.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (event) => {
      if (!drag) return;
      state.yaw += (event.clientX - drag[0]) * 0.01;
      state.pitch = Math.max(-1.5, Math.min(1.5, state.pitch + (event.clientY - drag[1]) * 0.01));
      drag = [event.clientX, event.clientY];
      this.render();
    });
  },

  draw(map, key) {
    if (!this.gl) return;
    const gl = this.gl;
    if (key !== this.textureKey) {
      const levels = mipChain(map);
      gl.bindTexture(gl.TEXTURE_2D, this.texture);
      levels.forEach((level, k) => gl.texImage2D(gl.TEXTURE_2D, k, gl.RGBA16F, level.width, level.height, 0,
                                                 gl.RGBA, gl.FLOAT, level.rgba));
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, levels.length - 1);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
      this.textureKey = key;
      this.map = map;
    }
    this.render();
  },

  render() {
    if (!this.gl || !this.map) return;
    const gl = this.gl, program = this.program, size = gl.canvas.height;
    const uniform = (name) => gl.getUniformLocation(program, name);
    gl.uniformMatrix3fv(uniform("rotation"), false, rotationMatrix(state.yaw, state.pitch));
    gl.uniform1f(uniform("gain"), Math.pow(2, exposure()));
    gl.uniform1f(uniform("size"), size);
    gl.viewport(0, 0, gl.canvas.width, gl.canvas.height);
    const roughLod = Math.max(0, Math.log2(this.map.height / ROUGH_MIP_HEIGHT));
    [0, roughLod].forEach((lod, k) => {
      gl.uniform2f(uniform("origin"), k * size, 0);
      gl.uniform1f(uniform("lod"), lod);
      gl.enable(gl.SCISSOR_TEST);
      gl.scissor(k * size, 0, size, size);
      gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
    });
  },
};

// ---- the render loop: one sprite sheet of frames per method ----

function buildLoop(scene) {
  stopLoop();
  const loop = $("loop");
  loop.replaceChildren();
  for (const name of scene.loop.sheets) {
    const figure = document.createElement("figure");
    figure.className = "panel";
    figure.innerHTML = `<figcaption>${name}</figcaption><div class="loop-frame" data-method="${name}"></div>`;
    const frame = figure.querySelector(".loop-frame");
    frame.style.backgroundImage = `url("${scene.base}/loop/${name}.jpg")`;
    frame.style.backgroundSize = `${scene.loop.frames * 100}% 100%`;
    loop.appendChild(figure);
  }
  showLoopFrame(0);
}

function showLoopFrame(k) {
  const frames = state.scene.loop.frames;
  state.loopFrame = k % frames;
  const x = frames > 1 ? (100 * state.loopFrame) / (frames - 1) : 0;
  for (const frame of document.querySelectorAll(".loop-frame")) frame.style.backgroundPosition = `${x}% 0`;
  $("loop-frame").textContent = `${state.loopFrame + 1} / ${frames}`;
}

function stopLoop() {
  clearInterval(state.loopTimer);
  state.loopTimer = null;
  $("loop-play").textContent = "Play";
}

function toggleLoop() {
  if (state.loopTimer) return stopLoop();
  state.loopTimer = setInterval(() => showLoopFrame(state.loopFrame + 1), 1000 / LOOP_FPS);
  $("loop-play").textContent = "Pause";
}

// ---- selection ----

function selectPoint(name) {
  state.point = name;
  $("selected-point").textContent = name;
  for (const mark of document.querySelectorAll("#roi .point")) {
    mark.classList.toggle("selected", mark.dataset.point === name);
  }
  updatePanels();
  updateHdrViews().catch(reportError);
}

function selectScene(name) {
  const scene = VIEWER.scenes.find((s) => s.name === name);
  state.scene = scene;
  for (const id of ["method-a", "method-b"]) {
    $(id).replaceChildren(...scene.sources.map((s) => new Option(s === "truth" ? "ground truth" : s, s)));
  }
  $("method-a").value = "truth";
  $("method-b").value = scene.methods[0];
  const slider = $("exposure");
  slider.min = scene.exposure - EXPOSURE_RANGE;
  slider.max = scene.exposure + EXPOSURE_RANGE;
  slider.value = scene.exposure;
  $("exposure-value").textContent = scene.exposure;
  drawMap(scene);
  buildPanels(scene);
  buildLoop(scene);
  selectPoint(scene.points[0].name);
}

function reportError(error) {
  console.error(error);
}

function init() {
  $("scene").replaceChildren(...VIEWER.scenes.map((s) => new Option(s.name, s.name)));
  $("scene").addEventListener("change", (event) => selectScene(event.target.value));
  for (const id of ["method-a", "method-b"]) $(id).addEventListener("change", () => updateHdrViews().catch(reportError));
  $("ab-toggle").addEventListener("click", () => {
    state.showing = state.showing === "a" ? "b" : "a";
    $("ab-toggle").textContent = `Show ${state.showing === "a" ? "B" : "A"}`;
    updateHdrViews().catch(reportError);
  });
  $("exposure").addEventListener("input", () => {
    $("exposure-value").textContent = $("exposure").value;
    updateHdrViews().catch(reportError);
  });
  $("loop-play").addEventListener("click", toggleLoop);
  sphere.init();
  selectScene(VIEWER.scenes[0].name);
}

init();
