// ballast model view: WebGL2 sphere impostors (one quad a ball), lines for force chains, walls and
// the domain box; orbit/pan/zoom, slice, picking, frame slider (series) and live polling.
"use strict";
(function () {
  const t0 = performance.now();
  const DATA = JSON.parse(document.getElementById("ballast-data").textContent);
  const $ = (id) => document.getElementById(id);
  const hash = new URLSearchParams(location.hash.slice(1));

  function b64(s) {
    const bin = atob(s || "");
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  const f32 = (s) => new Float32Array(b64(s).buffer);
  const u32 = (s) => new Uint32Array(b64(s).buffer);

  // A frame as typed arrays (decoded once).
  function decode(f) {
    if (!f) return null;
    return {
      step: f.step, time: f.time, n: f.n,
      ids: u32(f.ids), pos: f32(f.pos), radius: f32(f.radius), vel: f32(f.vel), force: f32(f.force),
      value: f32(f.value), color: b64(f.color), chains: u32(f.chains), chainForce: f32(f.chainForce),
      bar: f.bar, legend: f.legend, walls: f.walls, box: f.box, domain: f.domain,
    };
  }
  let frames = DATA.frames.map(decode);
  let cur = frames.length ? frames.length - 1 : -1;
  const frame = () => (cur >= 0 ? frames[cur] : null);

  // ------------------------------------------------------------------ numbers and DOM
  // The picture code's SI prefixes: only these units take one; masses take it on the gram.
  const PREFIXABLE = ["Pa", "m", "N", "m/s", "J", "s", "g", "N/m", "Pa/m"];
  function si(v, unit) {
    if (!isFinite(v)) return String(v) + " " + unit;
    if (unit === "kg") return si(v * 1e3, "g");
    const a = Math.abs(v);
    const pre = [[1e9, "G"], [1e6, "M"], [1e3, "k"], [1, ""], [1e-3, "m"], [1e-6, "\u00b5"], [1e-9, "n"]];
    if (a === 0 || !PREFIXABLE.includes(unit)) return sig(v) + (unit && unit !== "-" ? " " + unit : "");
    for (const [f, p] of pre) {
      if (a >= f * 0.9999) {
        if (unit === "m" && f > 1) return sig(v) + " m";
        return sig(v / f) + " " + p + unit;
      }
    }
    return v.toExponential(2) + " " + unit;
  }
  function sig(v) {
    const a = Math.abs(v);
    if (a === 0) return "0";
    if (a >= 1e6 || a < 1e-3) return v.toExponential(2);
    return String(Number(v.toPrecision(3)));
  }
  function stateText(f, extra) {
    if (!f) return "no balls yet";
    return "step " + f.step + ", t = " + si(f.time, "s") + ", " + f.n + " balls" + (extra || "");
  }

  function showBar(f) {
    const ramp = $("bar-ramp"), body = $("bar-body");
    body.querySelectorAll(".tick").forEach((e) => e.remove());
    $("legend").textContent = "";
    if (!f) return;
    if (f.bar) {
      const b = f.bar;
      $("bar-title").textContent = b.name + (b.unit && b.unit !== "-" ? " (" + b.unit + ")" : "");
      body.style.display = "";
      ramp.style.background = "linear-gradient(to top, " + b.stops.join(", ") + ")";
      const span = b.hi - b.lo;
      for (const [v, label] of b.ticks) {
        const t = span > 0 ? (v - b.lo) / span : 0;
        if (t < -1e-9 || t > 1 + 1e-9) continue;
        const d = document.createElement("div");
        d.className = "tick";
        d.style.top = (100 * (1 - t)).toFixed(2) + "%";
        d.textContent = label;
        body.appendChild(d);
      }
    } else {
      $("bar-title").textContent = f.legend.length ? "groups" : "balls";
      body.style.display = "none";
      for (const [name, css] of f.legend) {
        const row = document.createElement("div");
        const sw = document.createElement("span");
        sw.className = "swatch";
        sw.style.background = css;
        row.appendChild(sw);
        row.appendChild(document.createTextNode(name));
        $("legend").appendChild(row);
      }
    }
    let fmax = 0;
    for (let i = 0; i < f.chainForce.length; i++) fmax = Math.max(fmax, f.chainForce[i]);
    $("chain-note").textContent = f.chainForce.length ? "force chains: " + f.chainForce.length + ", largest " + si(fmax, "N") : "";
  }

  // ------------------------------------------------------------------ WebGL
  const canvas = $("gl");
  let gl = null;
  try {
    gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    gl = null;
  }
  function noGL() {
    $("nogl").style.display = "block";
    document.body.setAttribute("data-webgl", "none");
  }

  // Sphere impostors. The quad of each ball faces the ray to its centre and just covers its
  // silhouette (the cone of half-angle asin(r/d) cuts that plane in a circle of radius
  // r d / sqrt(d^2 - r^2)), so few fragments are discarded; the fragment shader intersects the
  // exact sphere. `flat` (drawn while the view moves): the quad sits at the depth of the
  // sphere's nearest point and the shader writes no depth, so the depth test runs before the
  // shader and hidden balls (drawn after nearer ones) cost no shading.
  const SPHERE_VS = `#version 300 es
  layout(location=1) in vec3 center;
  layout(location=2) in float radius;
  layout(location=3) in vec3 color;
  uniform mat4 view, proj;
  uniform bool ortho, flatDepth;
  uniform vec3 sliceN; uniform float sliceLo, sliceHi;
  out vec3 vQuad; out vec3 vCenter; out float vRad; out vec3 vColor;
  void main() {
    float s = dot(center, sliceN);
    if (s < sliceLo || s > sliceHi) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }
    vec2 corner = vec2((gl_VertexID & 1) == 1 ? 1.0 : -1.0, (gl_VertexID & 2) == 2 ? 1.0 : -1.0);
    vec4 c = view * vec4(center, 1.0);
    vCenter = c.xyz; vRad = radius; vColor = color;
    vec3 near;
    if (ortho) {
      vQuad = c.xyz + vec3(corner * radius, 0.0);
      near = c.xyz + vec3(0.0, 0.0, radius);
    } else {
      float d = length(c.xyz);
      vec3 w = c.xyz / max(d, 1e-30);
      vec3 u = normalize(cross(w, vec3(0.0, 1.0, 0.0)));
      vec3 v = cross(u, w);
      float h = radius * d * inversesqrt(max(d * d - radius * radius, 1e-6 * d * d));
      vQuad = c.xyz + (corner.x * u + corner.y * v) * h;
      near = c.xyz * (1.0 - radius / max(d, radius));
    }
    gl_Position = proj * vec4(vQuad, 1.0);
    if (flatDepth) {
      vec4 n = proj * vec4(near, 1.0);
      gl_Position.z = clamp(n.z / n.w, -1.0, 1.0) * gl_Position.w;
    }
  }`;
  const SPHERE_FS_BODY = `
  in vec3 vQuad; in vec3 vCenter; in float vRad; in vec3 vColor;
  uniform mat4 proj; uniform bool ortho;
  out vec4 outColor;
  void main() {
    vec3 ro = ortho ? vec3(vQuad.xy, 0.0) : vec3(0.0);
    vec3 rd = ortho ? vec3(0.0, 0.0, -1.0) : normalize(vQuad);
    vec3 oc = ro - vCenter;
    float b = dot(oc, rd);
    float h = b * b - (dot(oc, oc) - vRad * vRad);
    if (h < 0.0) discard;
    vec3 hit = ro + (-b - sqrt(h)) * rd;
    vec3 n = (hit - vCenter) / vRad;
    float light = 0.45 + 0.55 * max(dot(n, -rd), 0.0);
    outColor = vec4(vColor * light, 1.0);
    DEPTH
  }`;
  const SPHERE_FS = "#version 300 es\n  precision highp float;" + SPHERE_FS_BODY.replace("DEPTH",
    "vec4 clip = proj * vec4(hit, 1.0);\n    gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;");
  const SPHERE_FS_FLAT = "#version 300 es\n  precision highp float;" + SPHERE_FS_BODY.replace("DEPTH", "");
  // A moving view's balls: one point sprite each (a quarter of the vertices), a shaded disc at
  // the depth of the sphere's nearest point.
  const POINT_VS = `#version 300 es
  layout(location=1) in vec3 center;
  layout(location=2) in float radius;
  layout(location=3) in vec3 color;
  uniform mat4 view, proj;
  uniform bool ortho;
  uniform float pxPerUnit;
  uniform vec3 sliceN; uniform float sliceLo, sliceHi;
  out vec3 vColor;
  void main() {
    float s = dot(center, sliceN);
    if (s < sliceLo || s > sliceHi) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); gl_PointSize = 1.0; return; }
    vec4 c = view * vec4(center, 1.0);
    vColor = color;
    vec3 near = ortho ? c.xyz + vec3(0.0, 0.0, radius) : c.xyz * (1.0 - radius / max(length(c.xyz), radius));
    vec4 n = proj * vec4(near, 1.0);
    gl_Position = proj * c;
    gl_Position.z = clamp(n.z / n.w, -1.0, 1.0) * gl_Position.w;
    gl_PointSize = max(1.0, 2.0 * radius * proj[1][1] * pxPerUnit / gl_Position.w);
  }`;
  const POINT_FS = `#version 300 es
  precision mediump float;
  in vec3 vColor; out vec4 outColor;
  void main() {
    vec2 q = 2.0 * gl_PointCoord - 1.0;
    float r2 = dot(q, q);
    if (r2 > 1.0) discard;
    outColor = vec4(vColor * (0.45 + 0.55 * sqrt(1.0 - r2)), 1.0);
  }`;
  // A moving view's picture, drawn without multisampling (each pixel is its centre's ball, as
  // the search for hidden balls assumes), copied onto the canvas of the same size.
  const COPY_VS = `#version 300 es
  out vec2 uv;
  void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    uv = 0.5 * p + 0.5;
    gl_Position = vec4(p, 0.0, 1.0);
  }`;
  const COPY_FS = `#version 300 es
  precision mediump float;
  in vec2 uv; uniform sampler2D img; out vec4 outColor;
  void main() { outColor = texture(img, uv); }`;
  const LINE_VS = `#version 300 es
  layout(location=0) in vec3 p;
  layout(location=1) in vec4 color;
  uniform mat4 view, proj;
  out vec4 vColor;
  void main() { vColor = color; gl_Position = proj * view * vec4(p, 1.0); }`;
  const LINE_FS = `#version 300 es
  precision mediump float;
  in vec4 vColor; out vec4 outColor;
  void main() { outColor = vColor; }`;

  function program(vs, fs) {
    const mk = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, mk(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, mk(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const u = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const name = gl.getActiveUniform(p, i).name;
      u[name] = gl.getUniformLocation(p, name);
    }
    return { p, u };
  }

  let sphereProg, flatProg, pointProg, copyProg, maxPoint = 1, pointVao, lineProg, sphereVao, lineVao, bufs = {}, lineCounts = { chains: 0, walls: 0, box: 0, moving: 0 };
  function setupGL() {
    sphereProg = program(SPHERE_VS, SPHERE_FS);
    flatProg = program(SPHERE_VS, SPHERE_FS_FLAT);
    pointProg = program(POINT_VS, POINT_FS);
    copyProg = program(COPY_VS, COPY_FS);
    maxPoint = gl.getParameter(gl.ALIASED_POINT_SIZE_RANGE)[1];
    lineProg = program(LINE_VS, LINE_FS);
    sphereVao = gl.createVertexArray();
    gl.bindVertexArray(sphereVao);
    // Four vertices a ball, each with the ball's attributes, and two triangles of indices:
    // software GL (SwiftShader) runs an instanced draw instance by instance, a hundred times
    // slower than one draw of the same vertices.
    const attr = (loc, size, type, norm) => {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, norm, 0, 0);
      return b;
    };
    bufs.pos = attr(1, 3, gl.FLOAT, false);
    bufs.radius = attr(2, 1, gl.FLOAT, false);
    bufs.color = attr(3, 3, gl.UNSIGNED_BYTE, true);
    // The balls drawn (those not hidden), as two triangles each.
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
    // The same arrays as points: every fourth vertex, the balls drawn by index.
    pointVao = gl.createVertexArray();
    gl.bindVertexArray(pointVao);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
    for (const [loc, b, size, type, norm, bytes] of [[1, bufs.pos, 3, gl.FLOAT, false, 12], [2, bufs.radius, 1, gl.FLOAT, false, 4],
      [3, bufs.color, 3, gl.UNSIGNED_BYTE, true, 3]]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, norm, 4 * bytes, 0);
    }
    lineVao = gl.createVertexArray();
    gl.bindVertexArray(lineVao);
    bufs.lineP = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.lineP);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    bufs.lineC = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.lineC);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribPointer(1, 4, gl.UNSIGNED_BYTE, true, 0, 0);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
    gl.bindVertexArray(null);
  }

  // Upload a frame: the balls' vertex arrays (four vertices a ball, ball i as vertices 4i to
  // 4i + 3), then one line buffer (chains, walls, box in that order) and the chains a moving
  // view draws (the MOVE_CHAINS strongest, in the same order).
  function uploadBalls(f) {
    const n = f.n, pos = new Float32Array(12 * n), rad = new Float32Array(4 * n), col = new Uint8Array(12 * n);
    const p = f.pos, r = f.radius, c = f.color;
    for (let i = 0; i < n; i++) {
      for (let v = 0; v < 4; v++) {
        const o = 4 * i + v;
        pos[3 * o] = p[3 * i]; pos[3 * o + 1] = p[3 * i + 1]; pos[3 * o + 2] = p[3 * i + 2];
        rad[o] = r[i];
        col[3 * o] = c[3 * i]; col[3 * o + 1] = c[3 * i + 1]; col[3 * o + 2] = c[3 * i + 2];
      }
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.pos);
    gl.bufferData(gl.ARRAY_BUFFER, pos, gl.STATIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.radius);
    gl.bufferData(gl.ARRAY_BUFFER, rad, gl.STATIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.color);
    gl.bufferData(gl.ARRAY_BUFFER, col, gl.STATIC_DRAW);
    shown = null;
  }
  function upload(f) {
    if (!gl || !f) return;
    uploadBalls(f);
    const P = [], C = [];
    let fmax = 0;
    for (let k = 0; k < f.chainForce.length; k++) fmax = Math.max(fmax, f.chainForce[k]);
    for (let k = 0; k < f.chainForce.length; k++) {
      const a = f.chains[2 * k], b = f.chains[2 * k + 1];
      P.push(f.pos[3 * a], f.pos[3 * a + 1], f.pos[3 * a + 2], f.pos[3 * b], f.pos[3 * b + 1], f.pos[3 * b + 2]);
      // Red, from faint to opaque with the force: the strong chains stand out.
      const t = fmax > 0 ? f.chainForce[k] / fmax : 0;
      const c = [200, 30, 30, Math.round(255 * Math.min(1, 0.06 + 1.2 * t))];
      C.push(...c, ...c);
    }
    lineCounts.chains = P.length / 3;
    const nc = f.chainForce.length;
    let strong = Array.from(f.chainForce.keys());
    if (nc > MOVE_CHAINS) strong = strong.sort((x, y) => f.chainForce[y] - f.chainForce[x] || x - y).slice(0, MOVE_CHAINS).sort((x, y) => x - y);
    const li = new Uint32Array(2 * strong.length);
    strong.forEach((k, j) => { li[2 * j] = 2 * k; li[2 * j + 1] = 2 * k + 1; });
    lineCounts.moving = li.length;
    gl.bindVertexArray(lineVao);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, li, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    for (const w of f.walls) {
      const n = w.length / 3;
      for (let i = 0; i < n; i++) {
        const j = (i + 1) % n;
        P.push(w[3 * i], w[3 * i + 1], w[3 * i + 2], w[3 * j], w[3 * j + 1], w[3 * j + 2]);
        C.push(40, 90, 160, 255, 40, 90, 160, 255);
      }
    }
    lineCounts.walls = P.length / 3 - lineCounts.chains;
    if (f.box && f.domain) {
      const [x0, y0, z0, x1, y1, z1] = f.box;
      const c = [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]];
      const edges = [0, 1, 1, 2, 2, 3, 3, 0, 4, 5, 5, 6, 6, 7, 7, 4, 0, 4, 1, 5, 2, 6, 3, 7];
      for (const e of edges) {
        P.push(...c[e]);
        C.push(90, 90, 90, 255);
      }
    }
    lineCounts.box = P.length / 3 - lineCounts.chains - lineCounts.walls;
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.lineP);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(P), gl.DYNAMIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, bufs.lineC);
    gl.bufferData(gl.ARRAY_BUFFER, new Uint8Array(C), gl.DYNAMIC_DRAW);
  }

  // ------------------------------------------------------------------ camera
  const cam = { target: [0, 0, 0], radius: 1, az: 0, el: 0, dist: 3, ortho: false, fov: 0.6 };
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => {
    const l = Math.hypot(a[0], a[1], a[2]) || 1;
    return [a[0] / l, a[1] / l, a[2] / l];
  };
  // Unit vector from the target to the eye; az = el = 0 looks along +y (x right, z up).
  function eyeDir(az = cam.az, el = cam.el) {
    return [Math.sin(az) * Math.cos(el), -Math.cos(az) * Math.cos(el), Math.sin(el)];
  }
  function basis(az = cam.az, el = cam.el) {
    const d = eyeDir(az, el);
    const fwd = [-d[0], -d[1], -d[2]];
    let right = cross(fwd, [0, 0, 1]);
    if (Math.hypot(...right) < 1e-6) right = [Math.cos(az), Math.sin(az), 0];
    right = norm(right);
    const up = cross(right, fwd);
    return { d, fwd, right, up };
  }
  function viewMatrix() {
    const { d, fwd, right, up } = basis();
    const eye = [cam.target[0] + d[0] * cam.dist, cam.target[1] + d[1] * cam.dist, cam.target[2] + d[2] * cam.dist];
    // Column-major.
    return [right[0], up[0], -fwd[0], 0, right[1], up[1], -fwd[1], 0, right[2], up[2], -fwd[2], 0,
      -dot(right, eye), -dot(up, eye), dot(fwd, eye), 1];
  }
  const nearPlane = () => Math.max(cam.dist - 2 * cam.radius, cam.radius * 1e-3);
  function projMatrix(aspect) {
    const near = nearPlane(), far = cam.dist + 2 * cam.radius;
    if (cam.ortho) {
      const h = halfHeight(), w = h * aspect;
      return [1 / w, 0, 0, 0, 0, 1 / h, 0, 0, 0, 0, -2 / (far - near), 0, 0, 0, -(far + near) / (far - near), 1];
    }
    const f = 1 / Math.tan(cam.fov / 2);
    return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
  }
  // Half the height seen at the target's distance (the ortho scale matches the perspective).
  const halfHeight = () => cam.dist * Math.tan(cam.fov / 2);

  function fit(f) {
    if (!f || !f.box) return;
    const [x0, y0, z0, x1, y1, z1] = f.box;
    cam.target = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2];
    cam.radius = Math.max(0.5 * Math.hypot(x1 - x0, y1 - y0, z1 - z0), 1e-9);
    const aspect = canvas.clientWidth / Math.max(canvas.clientHeight, 1);
    const fovMin = aspect < 1 ? 2 * Math.atan(Math.tan(cam.fov / 2) * aspect) : cam.fov;
    cam.dist = (cam.radius / Math.sin(fovMin / 2)) * 1.02;
  }
  function setView(name) {
    const v = { xz: [0, 0], xy: [0, Math.PI / 2 - 1e-4], yz: [Math.PI / 2, 0], iso: [-0.6, 0.45] }[name] || [0, 0];
    cam.az = v[0];
    cam.el = v[1];
  }

  // ------------------------------------------------------------------ drawing
  let sliceAxis = -1;
  function sliceRange(f) {
    if (sliceAxis < 0 || !f || !f.box) return [-1e30, 1e30];
    const lo = f.box[sliceAxis], hi = f.box[sliceAxis + 3];
    const pos = lo + (hi - lo) * ($("slice-pos").value / 1000);
    const width = (hi - lo) * ($("slice-width").value / 1000);
    return [pos - width, pos];
  }
  // While the view moves (drag, wheel), frames are drawn flat-depth into a smaller canvas
  // (`moveScale` of the window per side, adapted to keep a frame near MOVE_MS), with at most
  // MOVE_CHAINS force chains (the strongest); the exact picture is drawn at full size when the
  // view rests.
  const MOVE_MS = 60, MOVE_CHAINS = 20000;
  let moveScale = 0.5, moving = false, restTimer = 0;

  // ------------------------------------------------------------------ hidden balls
  // Software GL pays for every ball it is given, hidden or not, so each frame draws only the
  // balls its view can show, nearest first. They are found on the CPU by rasterizing the balls'
  // outlines nearest first into a coarse grid over the image plane: a ball is kept when some
  // cell its outline touches is not already covered by nearer balls.
  //
  // The exact picture keeps every ball with a visible pixel: a ball covers the cells inside its
  // outline with the distance of its centre (no point of its front is farther), and a cell hides
  // a ball whose front (its centre's distance less its radius) lies beyond that. The outline of
  // a sphere in perspective is bounded exactly (inside: radius r/d about the image of the
  // centre; outside: the root below), so the picture is the one of all the balls.
  //
  // A moving view's grid is its pixels and its balls are flat discs at the depth of their
  // nearest point (as the point sprites): the first ball to cover a pixel's centre wins it, and
  // a ball that wins no pixel is not drawn (fewer balls than pixels are drawn).
  const CULL_CELLS = 1 << 20, CULL_BUCKETS = 1 << 16;
  let scratch = null;
  function cullScratch(n, cells) {
    if (!scratch || scratch.n < n) {
      scratch = {
        n, X: new Float32Array(n), Y: new Float32Array(n), rin: new Float32Array(n), rout: new Float32Array(n),
        front: new Float64Array(n), back: new Float64Array(n), state: new Uint8Array(n), key: new Uint32Array(n),
        order: new Uint32Array(n), count: new Uint32Array(CULL_BUCKETS + 1), raster: new Float64Array(0),
      };
    }
    if (scratch.raster.length < cells) scratch.raster = new Float64Array(cells);
    return scratch;
  }
  // The current view of `f` in an image plane of half-size `x1` by `y1` (perspective: the
  // plane at unit distance; ortho: metres): each ball's image (X, Y), inner and outer radius
  // of its outline, the distance of its front and (exact) of its centre; balls tested in
  // `order`, nearest first (returns their number); `flat`: a moving view's discs (depth of the
  // nearest point), `sprite`: drawn as points (radius r/z); `state` 0: not shown (outside the slice,
  // the view or before the near plane), 1: tested, 2: shown untested (cut by the near plane,
  // or on a face of the slice where rounding decides).
  function project(f, x1, y1, flat, sprite, cells) {
    const n = f.n, p = f.pos, rad = f.radius, S = cullScratch(n, cells);
    const { X, Y, rin, rout, front, back, state, key, order, count } = S;
    const { d, fwd, right, up } = basis();
    const [ex, ey, ez] = [0, 1, 2].map((k) => cam.target[k] + d[k] * cam.dist);
    const [rx, ry, rz] = right, [ux, uy, uz] = up, [fx, fy, fz] = fwd;
    const near = nearPlane(), ortho = cam.ortho;
    const [slo, shi] = sliceRange(f), axis = sliceAxis;
    const tol = 1e-6 * (Math.abs(slo) + Math.abs(shi) + cam.radius);
    let fmin = Infinity, fmax = -Infinity;
    for (let i = 0; i < n; i++) {
      let st = 1;
      if (axis >= 0) {
        const s = p[3 * i + axis];
        st = s < slo - tol || s > shi + tol ? 0 : s < slo + tol || s > shi - tol ? 2 : 1;
      }
      const dx = p[3 * i] - ex, dy = p[3 * i + 1] - ey, dz = p[3 * i + 2] - ez, r = rad[i];
      const x = dx * rx + dy * ry + dz * rz, y = dx * ux + dy * uy + dz * uz, z = dx * fx + dy * fy + dz * fz;
      if (z + r <= near) st = 0;
      else if (z - r <= near && st) st = 2;
      state[i] = st;
      if (st !== 1) continue;
      let cx, cy, ri, ro, fr, bk;
      if (ortho) {
        cx = x; cy = y; ri = ro = r; fr = z - r; bk = flat ? fr : z;
      } else {
        cx = x / z; cy = y / z;
        const dd = Math.sqrt(x * x + y * y + z * z);
        if (sprite) {
          ri = ro = r / z;
        } else {
          // The ray through image point C + e meets the sphere for |e| <= r/d and misses it
          // for |e| beyond the root of (z² − r²) e² − 2 r² |C| e − r² (1 + |C|²).
          const c2 = cx * cx + cy * cy, c = Math.sqrt(c2), q = z * z - r * r;
          ri = r / dd;
          ro = (r * r * c + r * Math.sqrt(r * r * c2 + q * (c2 + 1))) / q;
        }
        // A flat disc lies at the depth of the sphere's nearest point.
        if (flat) fr = bk = z * (1 - r / dd);
        else {
          fr = dd - r;
          bk = dd;
        }
      }
      if (cx + ro < -x1 || cx - ro > x1 || cy + ro < -y1 || cy - ro > y1) {
        state[i] = 0;
        continue;
      }
      X[i] = cx; Y[i] = cy; rin[i] = ri; rout[i] = ro; front[i] = fr; back[i] = bk;
      if (fr < fmin) fmin = fr;
      if (fr > fmax) fmax = fr;
    }
    // Nearest first: a counting sort on the distance of the front.
    count.fill(0);
    const kf = (CULL_BUCKETS - 1) / Math.max(fmax - fmin, 1e-300);
    let m = 0;
    for (let i = 0; i < n; i++) {
      if (state[i] !== 1) continue;
      count[(key[i] = ((front[i] - fmin) * kf) | 0) + 1]++;
      m++;
    }
    for (let j = 0; j < CULL_BUCKETS; j++) count[j + 1] += count[j];
    for (let i = 0; i < n; i++) if (state[i] === 1) order[count[key[i]]++] = i;
    return m;
  }
  // The balls of `f` the current view shows, nearest first (indices into the frame), through a
  // grid of W x H cells over the image plane (half-size x1 by y1); `flat`: a moving view's
  // discs (`sprite`: points), the grid its pixels.
  function cullPass(f, x1, y1, W, H, flat, sprite) {
    const m = project(f, x1, y1, flat, sprite, W * H), S = scratch, n = f.n;
    const { X, Y, rin, rout, front, back, state, order, raster } = S;
    const cell = (2 * y1) / H, half = flat ? 0 : Math.SQRT1_2;
    raster.fill(Infinity, 0, W * H);
    const out = new Uint32Array(n);
    let o = 0;
    // Cell (i, j) spans [i, i + 1] x [j, j + 1] in cell units: a disc of radius ro about the
    // image touches the cells whose centre lies within ro + √½ and covers those within
    // ri − √½ (a flat disc: those whose centre it covers, as a sprite does). Covering is
    // harmless for a ball found hidden: its cells are all nearer.
    for (let k = 0; k < m; k++) {
      const i = order[k];
      const cx = (X[i] + x1) / cell, cy = (Y[i] + y1) / cell, fr = front[i], bk = back[i];
      let ro = rout[i] / cell, ri = rin[i] / cell;
      // A point is at least a pixel wide; a pixel's centre within a tenth of a pixel of an
      // outline is left to the next ball as well (the GPU's rounding decides it).
      if (sprite) ro = ri = Math.max(ro, 0.5);
      ro += half + (flat ? 0.1 : 0);
      ri -= half + (flat ? 0.1 : 0);
      const ro2 = ro * ro, ri2 = ri > 0 ? ri * ri : -1;
      const ja = Math.max(0, Math.ceil(cy - ro - 0.5)), jb = Math.min(H - 1, Math.floor(cy + ro - 0.5));
      let seen = false;
      for (let j = ja; j <= jb; j++) {
        const dy = j + 0.5 - cy, row = j * W, wo = Math.sqrt(Math.max(ro2 - dy * dy, 0));
        const ia = Math.max(0, Math.ceil(cx - wo - 0.5)), ib = Math.min(W - 1, Math.floor(cx + wo - 0.5));
        if (dy * dy <= ri2) {
          const wi = Math.sqrt(ri2 - dy * dy);
          const ca = Math.max(ia, Math.ceil(cx - wi - 0.5)), cb = Math.min(ib, Math.floor(cx + wi - 0.5));
          for (let ii = ia; ii <= ib; ii++) {
            const v = raster[row + ii];
            if (v >= fr) seen = true;
            if (ii >= ca && ii <= cb && v > bk) raster[row + ii] = bk;
          }
        } else if (!seen) {
          for (let ii = ia; ii <= ib; ii++) {
            if (raster[row + ii] >= fr) {
              seen = true;
              break;
            }
          }
        }
      }
      if (seen) out[o++] = i;
    }
    for (let i = 0; i < n; i++) if (state[i] === 2) out[o++] = i;
    return out.subarray(0, o);
  }
  // The balls a frame draws (uploaded as indices to the points or the quads), computed again
  // when the camera, the slice or the frame changed. The exact picture's grid has cells of
  // about a third of a typical ball's image (finer finds more hidden balls and costs more),
  // no finer than a pixel.
  let shown = null, cullOn = true;
  function shownBalls(f, fast, w, h, points) {
    const key = [fast, points, cam.ortho, w, h, sliceAxis, ...sliceRange(f), cam.fov, cam.az, cam.el, cam.dist, ...cam.target].join(";");
    if (shown && shown.f === f && shown.key === key) return shown;
    const t0 = performance.now();
    const t = cam.ortho ? halfHeight() : Math.tan(cam.fov / 2), x1 = (t * w) / h, y1 = t;
    let W = w, H = h;
    if (!fast) {
      if (f.rmean === undefined) f.rmean = f.radius.reduce((a, b) => a + b, 0) / Math.max(f.n, 1);
      const typ = (cam.ortho ? f.rmean : f.rmean / cam.dist) / 3;
      const cell = Math.max(typ, (2 * y1) / h, Math.sqrt((4 * x1 * y1) / CULL_CELLS) * 1.001);
      H = Math.max(1, Math.ceil((2 * y1) / cell));
      W = Math.max(1, Math.ceil((2 * x1) / cell));
    }
    const balls = cullOn ? cullPass(f, (y1 * W) / H, y1, W, H, fast, points) : Uint32Array.from(f.radius.keys());
    if (points) {
      gl.bindVertexArray(pointVao);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, balls, gl.STREAM_DRAW);
    } else {
      const quads = new Uint32Array(6 * balls.length);
      for (let k = 0; k < balls.length; k++) {
        const b = 4 * balls[k], o = 6 * k;
        quads[o] = b; quads[o + 1] = b + 1; quads[o + 2] = b + 2; quads[o + 3] = b + 2; quads[o + 4] = b + 1; quads[o + 5] = b + 3;
      }
      gl.bindVertexArray(sphereVao);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, quads, gl.STREAM_DRAW);
    }
    gl.bindVertexArray(null);
    shown = { f, key, count: balls.length, ms: performance.now() - t0 };
    return shown;
  }
  // A moving frame took `ms`: step the moving picture's size down or up to stay near MOVE_MS
  // (a few sizes only: each change reallocates the canvas).
  const SCALES = [0.15, 0.2, 0.25, 0.35, 0.5, 0.7, 1];
  function adapt(ms) {
    const k = SCALES.indexOf(moveScale);
    if (ms > 1.3 * MOVE_MS && k > 0) moveScale = SCALES[k - 1];
    else if (ms < 0.4 * MOVE_MS && k < SCALES.length - 1) moveScale = SCALES[k + 1];
  }
  const target = { fb: null, tex: null, depth: null, w: 0, h: 0 };
  function moveTarget(w, h) {
    if (target.fb && target.w === w && target.h === h) return;
    if (!target.fb) {
      target.fb = gl.createFramebuffer();
      target.tex = gl.createTexture();
      target.depth = gl.createRenderbuffer();
    }
    target.w = w;
    target.h = h;
    gl.bindTexture(gl.TEXTURE_2D, target.tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, w, h, 0, gl.RGBA, gl.UNSIGNED_BYTE, null);
    for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
      [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]]) gl.texParameteri(gl.TEXTURE_2D, k, v);
    gl.bindRenderbuffer(gl.RENDERBUFFER, target.depth);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
    gl.bindFramebuffer(gl.FRAMEBUFFER, target.fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, target.tex, 0);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, target.depth);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }
  function draw(fast) {
    if (!gl) return;
    const f = frame();
    fast = fast && !!f;
    // A moving view draws into a smaller canvas that the browser stretches over the window.
    const dpr = (window.devicePixelRatio || 1) * (fast ? moveScale : 1);
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr)), h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    if (fast) {
      moveTarget(w, h);
      gl.bindFramebuffer(gl.FRAMEBUFFER, target.fb);
    }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.957, 0.957, 0.957, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    if (f) scene(f, fast ? flatProg : sphereProg, w, h, fast);
    if (fast) {
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
      gl.disable(gl.DEPTH_TEST);
      gl.useProgram(copyProg.p);
      gl.activeTexture(gl.TEXTURE0);
      gl.bindTexture(gl.TEXTURE_2D, target.tex);
      gl.uniform1i(copyProg.u.img, 0);
      gl.drawArrays(gl.TRIANGLES, 0, 3);
    }
  }
  function scene(f, prog, w, heightPx, fast) {
    const aspect = w / heightPx;
    const V = viewMatrix(), P = projMatrix(aspect);
    // Points while moving, unless the largest ball would be wider than a point can be.
    let rmax = 0;
    if (fast) {
      if (f.rmax === undefined) f.rmax = f.radius.reduce((a, b) => Math.max(a, b), 0);
      rmax = f.rmax;
    }
    const near = Math.max(cam.dist - cam.radius, cam.radius * 1e-3);
    const points = fast && 2 * rmax * P[5] * (heightPx / 2) / (cam.ortho ? 1 : near) < maxPoint;
    if (points) prog = pointProg;
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(prog.p);
    gl.uniformMatrix4fv(prog.u.view, false, V);
    gl.uniformMatrix4fv(prog.u.proj, false, P);
    gl.uniform1i(prog.u.ortho, cam.ortho ? 1 : 0);
    if (prog.u.flatDepth) gl.uniform1i(prog.u.flatDepth, fast ? 1 : 0);
    if (prog.u.pxPerUnit) gl.uniform1f(prog.u.pxPerUnit, heightPx / 2);
    const n = [0, 0, 0];
    if (sliceAxis >= 0) n[sliceAxis] = 1;
    const [lo, hi] = sliceRange(f);
    gl.uniform3fv(prog.u.sliceN, n);
    gl.uniform1f(prog.u.sliceLo, sliceAxis >= 0 ? lo : -1e30);
    gl.uniform1f(prog.u.sliceHi, sliceAxis >= 0 ? hi : 1e30);
    if ($("show-balls").checked) {
      const m = shownBalls(f, fast, w, heightPx, points).count;
      gl.bindVertexArray(points ? pointVao : sphereVao);
      if (points) gl.drawElements(gl.POINTS, m, gl.UNSIGNED_INT, 0);
      else gl.drawElements(gl.TRIANGLES, 6 * m, gl.UNSIGNED_INT, 0);
    }
    gl.useProgram(lineProg.p);
    gl.uniformMatrix4fv(lineProg.u.view, false, V);
    gl.uniformMatrix4fv(lineProg.u.proj, false, P);
    gl.bindVertexArray(lineVao);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    if ($("show-chains").checked && lineCounts.chains) {
      // Chains are drawn over the balls: they join centres, inside the spheres.
      gl.disable(gl.DEPTH_TEST);
      if (fast) gl.drawElements(gl.LINES, lineCounts.moving, gl.UNSIGNED_INT, 0);
      else gl.drawArrays(gl.LINES, 0, lineCounts.chains);
      gl.enable(gl.DEPTH_TEST);
    }
    if ($("show-walls").checked) gl.drawArrays(gl.LINES, lineCounts.chains, lineCounts.walls + lineCounts.box);
    gl.disable(gl.BLEND);
    gl.bindVertexArray(null);
  }
  let pending = false, lastMoveFrame = 0;
  function redraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      draw(false);
    });
  }
  // A frame of the moving view now, and the exact frame once it has rested for 180 ms.
  function redrawMoving() {
    moving = true;
    clearTimeout(restTimer);
    restTimer = setTimeout(() => {
      moving = false;
      redraw();
    }, 180);
    if (pending) return;
    pending = true;
    requestAnimationFrame((t) => {
      pending = false;
      if (!moving) return;
      // Frames in a row: their spacing is what a moving frame costs.
      if (lastMoveFrame && t - lastMoveFrame < 500) adapt(t - lastMoveFrame);
      lastMoveFrame = t;
      draw(true);
    });
  }

  // ------------------------------------------------------------------ picking
  function pick(px, py) {
    const f = frame();
    if (!f) return -1;
    const rect = canvas.getBoundingClientRect();
    const nx = (2 * (px - rect.left)) / rect.width - 1, ny = 1 - (2 * (py - rect.top)) / rect.height;
    const { d, fwd, right, up } = basis();
    const eye = [cam.target[0] + d[0] * cam.dist, cam.target[1] + d[1] * cam.dist, cam.target[2] + d[2] * cam.dist];
    const hh = halfHeight(), hw = hh * (rect.width / rect.height);
    let ro, rd;
    if (cam.ortho) {
      ro = [0, 1, 2].map((k) => eye[k] + right[k] * nx * hw + up[k] * ny * hh);
      rd = fwd;
    } else {
      ro = eye;
      rd = norm([0, 1, 2].map((k) => fwd[k] * cam.dist + right[k] * nx * hw + up[k] * ny * hh));
    }
    const [lo, hi] = sliceRange(f);
    let best = -1, bestT = Infinity;
    for (let i = 0; i < f.n; i++) {
      const c = [f.pos[3 * i], f.pos[3 * i + 1], f.pos[3 * i + 2]];
      if (sliceAxis >= 0 && (c[sliceAxis] < lo || c[sliceAxis] > hi)) continue;
      const oc = sub(ro, c), r = f.radius[i];
      const b = dot(oc, rd), h = b * b - (dot(oc, oc) - r * r);
      if (h < 0) continue;
      const t = -b - Math.sqrt(h);
      if (t > 0 && t < bestT) {
        bestT = t;
        best = i;
      }
    }
    return best;
  }
  function showInfo(i) {
    const f = frame(), box = $("info");
    if (!f || i < 0) {
      box.style.display = "none";
      return;
    }
    const v = (a) => [a[3 * i], a[3 * i + 1], a[3 * i + 2]];
    const vec = (a, unit) => "(" + v(a).map((x) => sig(x)).join(", ") + ") " + unit + "  |" + si(Math.hypot(...v(a)), unit) + "|";
    let s = "ball " + f.ids[i] + "\nradius   " + si(f.radius[i], "m") + "\nposition " + vec(f.pos, "m") + "\nvelocity " + vec(f.vel, "m/s") + "\nforce    " + vec(f.force, "N");
    if (f.bar && f.value.length) {
      s += "\n" + f.bar.name + " " + si(f.value[i], f.bar.si);
    }
    box.textContent = s;
    box.style.display = "block";
    box.setAttribute("data-ball", String(f.ids[i]));
  }

  // ------------------------------------------------------------------ interaction
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, pan: e.button === 2 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.pan) {
      const { right, up } = basis();
      const s = (2 * halfHeight()) / canvas.clientHeight;
      for (let k = 0; k < 3; k++) cam.target[k] += (-dx * right[k] + dy * up[k]) * s;
    } else {
      cam.az -= dx * 0.008;
      cam.el = Math.max(-1.55, Math.min(1.55, cam.el + dy * 0.008));
    }
    redrawMoving();
  });
  canvas.addEventListener("pointerup", (e) => {
    if (drag && Math.hypot(e.clientX - drag.x0, e.clientY - drag.y0) < 4) showInfo(pick(e.clientX, e.clientY));
    drag = null;
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    cam.dist *= Math.exp(e.deltaY * 0.001);
    cam.dist = Math.max(cam.dist, cam.radius * 0.05);
    redrawMoving();
  }, { passive: false });
  window.addEventListener("resize", redraw);
  $("view").addEventListener("change", (e) => {
    setView(e.target.value);
    fit(frame());
    redraw();
  });
  $("ortho").addEventListener("change", (e) => {
    cam.ortho = e.target.checked;
    redraw();
  });
  for (const id of ["show-balls", "show-chains", "show-walls", "slice-pos", "slice-width"]) $(id).addEventListener("input", redraw);
  $("slice-axis").addEventListener("change", (e) => {
    sliceAxis = Number(e.target.value);
    redraw();
  });
  function setFrame(k) {
    cur = k;
    const f = frame();
    upload(f);
    showBar(f);
    $("state").textContent = stateText(f);
    $("frame-label").textContent = f ? "step " + f.step + ", t = " + si(f.time, "s") : "";
    redraw();
  }
  $("frame").addEventListener("input", (e) => setFrame(Number(e.target.value)));

  // ------------------------------------------------------------------ live view
  function chart(h) {
    const wrap = document.createElement("div");
    const last = h.v.length ? h.v[h.v.length - 1] : NaN;
    wrap.textContent = h.name + ": " + si(last, h.unit);
    const c = document.createElement("canvas");
    wrap.appendChild(c);
    const W = (c.width = 300), H = (c.height = 54);
    const ctx = c.getContext("2d");
    if (h.v.length > 1) {
      const t0 = h.t[0], t1 = h.t[h.t.length - 1] || 1;
      let lo = Infinity, hi = -Infinity;
      for (const v of h.v) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      if (!(hi > lo)) { hi = lo + 1; lo -= 1; }
      ctx.strokeStyle = "#1f77b4";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      h.v.forEach((v, k) => {
        const x = ((h.t[k] - t0) / (t1 - t0 || 1)) * (W - 4) + 2, y = H - 3 - ((v - lo) / (hi - lo)) * (H - 6);
        k ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
      });
      ctx.stroke();
    }
    return wrap;
  }
  let version = -1, stopped = false;
  async function poll() {
    try {
      const st = await (await fetch("status", { cache: "no-store" })).json();
      if (st.version > 0 && st.version !== version) {
        version = st.version;
        const fr = await (await fetch("frame", { cache: "no-store" })).json();
        const first = frames.length === 0;
        frames = [decode(fr)];
        if (first) fit(frames[0]);
        setFrame(0);
      }
      const ratio = st.ratio === null || st.ratio === undefined ? "" : ", ratio " + sig(st.ratio);
      const stepEl = $("state");
      stepEl.textContent = "step " + (st.step === undefined ? "-" : st.step) + ", t = " + si(st.time || 0, "s") + ratio;
      stepEl.setAttribute("data-step", String(st.step === undefined ? -1 : st.step));
      $("run-state").textContent = st.running ? "cycling" : stopped ? "stop requested" : "idle";
      const charts = $("charts");
      charts.textContent = "";
      for (const h of st.histories || []) charts.appendChild(chart(h));
      if (hash.has("test-stop") && !stopped && st.running && st.step > 0) $("stop").click();
    } catch (e) {
      $("run-state").textContent = "connection lost: the run has ended or its view was stopped (" + e.message + ")";
    }
    setTimeout(poll, 250);
  }
  $("stop").addEventListener("click", async () => {
    stopped = true;
    document.body.setAttribute("data-stop", "sent");
    try {
      await fetch("stop", { method: "POST" });
      $("run-state").textContent = "stop requested";
    } catch (e) {
      $("run-state").textContent = "stop failed: " + e.message;
    }
  });

  // ------------------------------------------------------------------ start
  if (gl) {
    try {
      setupGL();
    } catch (e) {
      gl = null;
      $("nogl").textContent = "WebGL2 failed to start: " + e.message;
    }
  }
  if (!gl) noGL();
  if (hash.has("ortho")) {
    cam.ortho = true;
    $("ortho").checked = true;
  }
  if (hash.has("view")) {
    $("view").value = hash.get("view");
    setView(hash.get("view"));
  }
  if (frames.length > 1) {
    $("series").style.display = "block";
    $("frame").max = String(frames.length - 1);
    $("frame").value = String(cur);
  }
  fit(frame());
  setFrame(cur);
  if (DATA.live) {
    $("live").style.display = "block";
    poll();
  }
  if (gl) {
    draw(false);
    document.body.setAttribute("data-webgl", "2");
  }
  // From the script's start to the first frame queued: parsing, decoding, upload.
  const loadMs = performance.now() - t0;
  // `#bench` (for bench/view.sh and the tests): `ballastBench.frames(moving, n)` draws n
  // frames, one an animation frame, turning the view a little each time as a drag does, and
  // resolves with the mean time from frame to frame (ms), the moving picture's scale, the balls
  // drawn and the mean time spent finding them (ms); `picture(moving)` draws a frame and
  // returns its pixels' checksum, `cull(false)` draws every ball, `check()` compares the
  // pictures drawn with and without hidden balls in a few views (`#cullcheck` writes its
  // result into the page); `load` is the page's start (ms).
  if (gl && (hash.has("bench") || hash.has("cullcheck"))) {
    const bench = (window.ballastBench = {
      load: loadMs,
      cull(on) {
        cullOn = !!on;
        shown = null;
      },
      picture(fast) {
        draw(!!fast);
        const w = canvas.width, h = canvas.height, px = new Uint8Array(4 * w * h);
        gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
        let sum = 0, bg = 0;
        for (let i = 0; i < px.length; i += 4) {
          sum = (Math.imul(sum, 31) + ((px[i] << 16) | (px[i + 1] << 8) | px[i + 2])) | 0;
          if (px[i] === 244 && px[i + 1] === 244 && px[i + 2] === 244) bg++;
        }
        return { w, h, sum, background: bg, drawn: shown ? shown.count : 0 };
      },
      check() {
        const f = frame(), saved = { ...cam, target: cam.target.slice() }, out = [];
        const views = [["xz", false, -1, 1], ["iso", false, -1, 1], ["iso", true, -1, 1], ["iso", false, 0, 1], ["iso", false, -1, 0.45]];
        for (const [name, ortho, axis, zoom] of views) {
          setView(name);
          cam.ortho = ortho;
          cam.dist = saved.dist * zoom;
          sliceAxis = axis;
          $("slice-pos").value = axis >= 0 ? "500" : "1000";
          const row = [name + (ortho ? " ortho" : "") + (axis >= 0 ? " slice" : "") + (zoom < 1 ? " near" : "")];
          for (const fast of [false, true]) {
            bench.cull(true);
            const a = bench.picture(fast);
            bench.cull(false);
            const b = bench.picture(fast);
            row.push((fast ? "moving " : "still ") + (a.sum === b.sum ? "same" : "differs") + " " + a.drawn + "/" + f.n);
          }
          out.push(row.join(" "));
        }
        bench.cull(true);
        Object.assign(cam, saved);
        sliceAxis = -1;
        $("slice-pos").value = "1000";
        draw(false);
        return out.join("; ");
      },
      frames(fast, n) {
        return new Promise((done) => {
          const t = [];
          let cullMs = 0, last = null;
          const tick = (now) => {
            t.push(now);
            if (t.length > n) {
              // Wait for the GPU to finish the last frame (a one-pixel read).
              gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
              t[n] = performance.now();
              done({ ms: (t[n] - t[0]) / n, scale: fast ? moveScale : 1, drawn: last ? last.count : 0, cullMs: cullMs / n });
              return;
            }
            cam.az += 0.01;
            draw(fast);
            if (shown && shown !== last) cullMs += shown.ms;
            last = shown;
            if (fast) adapt(t.length > 1 ? now - t[t.length - 2] : MOVE_MS);
            requestAnimationFrame(tick);
          };
          requestAnimationFrame(tick);
        });
      },
    });
    if (hash.has("cullcheck")) {
      const d = document.createElement("div");
      d.id = "cull-check";
      d.textContent = bench.check();
      $("top").appendChild(d);
    }
  }
})();
