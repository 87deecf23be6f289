// The multisph viewer (multisph/post/viewer.py serves it): three.js points of one frame at a
// time, coloured by a field, with a frame slider, play / pause, a colour bar and its range,
// materials and the boundary shown or hidden, and mouse navigation. window.viewerState holds
// what the page shows (for the browser test and for debugging).
(function () {
  "use strict";
  var state = window.viewerState = {
    loaded: false, frame: 0, field: null, frames: 0, shown: 0, count: 0, stride: 1,
    draws: 0, colorSum: 0, errors: [], range: [0, 1], surfaces: 0
  };
  window.addEventListener("error", function (e) { state.errors.push(String(e.message)); });

  var $ = function (id) { return document.getElementById(id); };
  // the data: from the viewer's server, or embedded in the page (multisph report --viewer)
  var embedded = window.MULTISPH_STATIC || null;
  function api(path) {
    if (!embedded) return fetch(path).then(function (r) { return r.json(); });
    var query = new URLSearchParams(path.split("?")[1] || "");
    if (path.indexOf("api/run") === 0) return Promise.resolve(embedded.run);
    if (path.indexOf("api/surface") === 0) return Promise.resolve({ meshes: [] });
    var f = embedded.frames[Math.min(parseInt(query.get("i"), 10) || 0,
                                     embedded.frames.length - 1)];
    var field = query.get("field");
    if (!(field in f.values)) return Promise.resolve({ error: "the page holds no " + field });
    var d = {};
    for (var key in f) d[key] = f[key];
    d.values = f.values[field]; d.range = f.range[field];
    return Promise.resolve(d);
  }
  // matplotlib's viridis at 9 stops, interpolated linearly between them
  var VIRIDIS = [[0.267, 0.005, 0.329], [0.283, 0.141, 0.458], [0.254, 0.265, 0.530],
                 [0.207, 0.372, 0.553], [0.164, 0.471, 0.558], [0.128, 0.567, 0.551],
                 [0.135, 0.659, 0.518], [0.267, 0.749, 0.441], [0.478, 0.821, 0.318],
                 [0.741, 0.873, 0.150], [0.993, 0.906, 0.144]];
  function colormap(t, out, k) {
    t = Math.min(Math.max(isFinite(t) ? t : 0, 0), 1) * (VIRIDIS.length - 1);
    var i = Math.min(Math.floor(t), VIRIDIS.length - 2), f = t - i;
    for (var c = 0; c < 3; c++) out[k + c] = VIRIDIS[i][c] * (1 - f) + VIRIDIS[i + 1][c] * f;
  }

  var summary = null, data = null, hidden = {}, loading = false, playing = null;
  var renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  $("view").appendChild(renderer.domElement);
  var scene = new THREE.Scene();
  var camera = null;
  // round particles: a disc as the points' texture, its outside cut by the alpha test
  var disc = document.createElement("canvas");
  disc.width = disc.height = 64;
  var dctx = disc.getContext("2d");
  dctx.fillStyle = "#ffffff"; dctx.beginPath(); dctx.arc(32, 32, 30, 0, 2 * Math.PI); dctx.fill();
  var sprite = new THREE.CanvasTexture(disc);
  sprite.minFilter = sprite.magFilter = THREE.NearestFilter;  // no dark rim from filtering
  sprite.generateMipmaps = false;
  var fluid = new THREE.Points(new THREE.BufferGeometry(),
    new THREE.PointsMaterial({ size: 1, vertexColors: THREE.VertexColors, map: sprite,
                               alphaTest: 0.5 }));
  var walls = new THREE.Points(new THREE.BufferGeometry(),
    new THREE.PointsMaterial({ size: 1, color: 0x999999, map: sprite, alphaTest: 0.5 }));
  var bodies = new THREE.Points(new THREE.BufferGeometry(),  // moving bodies, brown
    new THREE.PointsMaterial({ size: 1, color: 0x8c5933, map: sprite, alphaTest: 0.5 }));
  scene.add(walls); scene.add(bodies); scene.add(fluid);
  var surfaces = new THREE.Group();  // the exported liquid surfaces of the frame (3D)
  scene.add(surfaces);
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  var sun = new THREE.DirectionalLight(0xffffff, 0.6);
  sun.position.set(1, 2, 1.5);
  scene.add(sun);
  var view = { centre: new THREE.Vector3(), radius: 1, theta: 0.6, phi: 1.1, zoom: 1 };

  function setStatus(text) { $("status").textContent = text; }

  function makeCamera(bounds) {
    var lo = bounds[0], hi = bounds[1];
    view.centre.set((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, ((lo[2] || 0) + (hi[2] || 0)) / 2);
    view.radius = Math.max(hi[0] - lo[0], hi[1] - lo[1], (hi[2] || 0) - (lo[2] || 0), 1e-6);
    if (summary.dim === 2) {
      camera = new THREE.OrthographicCamera(-1, 1, 1, -1, -10, 10);
    } else {
      camera = new THREE.PerspectiveCamera(40, 1, view.radius * 1e-3, view.radius * 100);
    }
    resize();
  }

  function placeCamera() {
    if (!camera) return;
    var w = renderer.domElement.clientWidth || window.innerWidth;
    var h = renderer.domElement.clientHeight || window.innerHeight;
    if (summary.dim === 2) {
      var half = 0.6 * view.radius / view.zoom, aspect = w / h;
      camera.left = -half * aspect; camera.right = half * aspect;
      camera.top = half; camera.bottom = -half;
      camera.position.set(view.centre.x, view.centre.y, 1);
      camera.lookAt(view.centre.x, view.centre.y, 0);
    } else {
      var r = 2.2 * view.radius / view.zoom;
      camera.position.set(view.centre.x + r * Math.sin(view.phi) * Math.sin(view.theta),
                          view.centre.y + r * Math.cos(view.phi),
                          view.centre.z + r * Math.sin(view.phi) * Math.cos(view.theta));
      camera.lookAt(view.centre);
      camera.aspect = w / h;
    }
    camera.updateProjectionMatrix();
    pointSizes();
  }

  function pointSizes() {
    var radius = summary.radius || view.radius / 100;
    var scale = parseFloat($("size").value);
    if (summary.dim === 2) {  // pixels: the spacing on screen
      var h = renderer.domElement.clientHeight || window.innerHeight;
      var pixels = 2 * radius * h / (camera.top - camera.bottom) * scale;
      fluid.material.size = walls.material.size = bodies.material.size = Math.max(pixels, 1);
      fluid.material.sizeAttenuation = walls.material.sizeAttenuation = false;
      bodies.material.sizeAttenuation = false;
    } else {  // world units, attenuated by the distance
      fluid.material.size = walls.material.size = bodies.material.size = 2 * radius * scale;
    }
  }

  function resize() {
    renderer.setSize(window.innerWidth, window.innerHeight);
    placeCamera();
    draw();
  }

  function draw() {
    if (!camera) return;
    renderer.render(scene, camera);
    state.draws += 1;
  }

  function colourBar() {
    var canvas = $("barcanvas"), ctx = canvas.getContext("2d"), rgb = [0, 0, 0];
    for (var y = 0; y < canvas.height; y++) {
      colormap(1 - y / (canvas.height - 1), rgb, 0);
      ctx.fillStyle = "rgb(" + rgb.map(function (v) { return Math.round(255 * v); }) + ")";
      ctx.fillRect(0, y, canvas.width, 1);
    }
    $("barname").textContent = state.field;
    $("barmax").textContent = " " + Number(state.range[1]).toPrecision(4);
    $("barmin").textContent = Number(state.range[0]).toPrecision(4);
  }

  function setPoints(points, flat, dim) {  // flat coordinates (dim per point) into a geometry
    var xyz = new Float32Array(flat.length / dim * 3);
    for (var m = 0; m < flat.length / dim; m++)
      for (var d = 0; d < dim; d++) xyz[3 * m + d] = flat[dim * m + d];
    var g = new THREE.BufferGeometry();
    g.addAttribute("position", new THREE.BufferAttribute(xyz, 3));
    points.geometry.dispose(); points.geometry = g;
  }

  function fill() {  // the frame's arrays into the geometry, with the colour range and filters
    if (!data) return;
    var dim = summary.dim, n = data.values.length;
    var lo = state.range[0], hi = state.range[1], span = hi > lo ? hi - lo : 1;
    var keep = [];
    for (var i = 0; i < n; i++) if (!hidden[data.material[i]]) keep.push(i);
    var pos = new Float32Array(3 * keep.length), col = new Float32Array(3 * keep.length);
    var sum = 0;
    for (var k = 0; k < keep.length; k++) {
      var j = keep[k];
      for (var c = 0; c < dim; c++) pos[3 * k + c] = data.positions[dim * j + c];
      colormap((data.values[j] - lo) / span, col, 3 * k);
      sum += col[3 * k] + 2 * col[3 * k + 1] + 3 * col[3 * k + 2];
    }
    var g = new THREE.BufferGeometry();
    g.addAttribute("position", new THREE.BufferAttribute(pos, 3));
    g.addAttribute("color", new THREE.BufferAttribute(col, 3));
    fluid.geometry.dispose(); fluid.geometry = g;
    setPoints(walls, data.boundary, dim);
    walls.visible = $("boundary").checked;
    var bb = data.bodies || [];
    setPoints(bodies, bb, dim);
    bodies.visible = $("bodies").checked;
    if (bb.length) $("bodiesrow").style.display = "block";
    state.bodies = bb.length / dim;
    state.shown = keep.length; state.colorSum = sum;
    colourBar();
    draw();
  }

  function loadSurfaces(position) {
    if (!summary.surfaces) return Promise.resolve();
    return api("api/surface?i=" + position).then(function (d) {
        if (d.error) { state.errors.push(d.error); return; }
        while (surfaces.children.length) {
          var old = surfaces.children.pop(); old.geometry.dispose();
        }
        d.meshes.forEach(function (m) {
          var g = new THREE.BufferGeometry();
          g.addAttribute("position", new THREE.BufferAttribute(new Float32Array(m.vertices), 3));
          g.setIndex(m.faces);
          g.computeVertexNormals();
          var k = summary.materials.indexOf(m.material);
          var colour = summary.colors[k >= 0 ? k : 0];
          surfaces.add(new THREE.Mesh(g, new THREE.MeshLambertMaterial(
            { color: colour, transparent: true, opacity: 0.6, side: THREE.DoubleSide })));
        });
        state.surfaces = d.meshes.length;
        surfaces.visible = $("surface").checked;
        draw();
      });
  }

  function load(position, autoRange) {
    if (loading) return Promise.resolve();
    loading = true;
    var url = "api/frame?i=" + position + "&field=" + encodeURIComponent(state.field);
    return api(url).then(function (d) {
      loading = false;
      if (d.error) { setStatus(d.error); state.errors.push(d.error); return; }
      data = d; state.frame = position; state.count = d.count; state.stride = d.stride;
      if (autoRange || !isFinite(parseFloat($("min").value))) {
        state.range = d.range.slice();
        $("min").value = d.range[0]; $("max").value = d.range[1];
      }
      if (!camera) makeCamera(bounds(d));
      $("time").textContent = "t = " + Number(d.time).toPrecision(4) + " s";
      setStatus("frame " + (position + 1) + " of " + state.frames + ", " + d.count +
                " particles" + (d.stride > 1 ? " (every " + d.stride + "th shown: " +
                d.shown + ")" : ""));
      fill();
      loadSurfaces(position);
      state.loaded = true;
    }).catch(function (e) { loading = false; setStatus(String(e)); state.errors.push(String(e)); });
  }

  function bounds(d) {
    var dim = summary.dim, lo = [Infinity, Infinity, 0], hi = [-Infinity, -Infinity, 0];
    var arrays = [d.positions, d.boundary, d.bodies || []];
    if (dim === 3) { lo[2] = Infinity; hi[2] = -Infinity; }
    arrays.forEach(function (a) {
      for (var i = 0; i < a.length; i += dim)
        for (var c = 0; c < dim; c++) {
          lo[c] = Math.min(lo[c], a[i + c]); hi[c] = Math.max(hi[c], a[i + c]);
        }
    });
    for (var c = 0; c < 3; c++) if (!isFinite(lo[c])) { lo[c] = 0; hi[c] = 1; }
    return [lo, hi];
  }

  function refresh() {  // new frames of a run still going
    if (embedded) return Promise.resolve(false);
    return api("api/run").then(function (s) {
      if (s.error) { setStatus(s.error); return; }
      var more = s.frames.length > state.frames;
      summary.frames = s.frames; state.frames = s.frames.length;
      $("frame").max = Math.max(state.frames - 1, 0);
      return more;
    });
  }

  function setup(s) {
    summary = s; state.frames = s.frames.length;
    document.title = s.name + " - multisph viewer";
    $("title").textContent = s.name + " (" + s.dim + "D)";
    var params = new URLSearchParams(window.location.search);
    var fields = s.fields.filter(function (f) { return f !== "particle_id"; });
    state.field = params.get("field") || (fields.indexOf("speed") >= 0 ? "speed" : fields[0]);
    fields.forEach(function (f) {
      var o = document.createElement("option"); o.value = o.textContent = f;
      if (f === state.field) o.selected = true;
      $("field").appendChild(o);
    });
    s.materials.forEach(function (name, i) {
      var l = document.createElement("label"), box = document.createElement("input");
      box.type = "checkbox"; box.checked = true; box.dataset.material = i;
      box.addEventListener("change", function () { hidden[i] = !box.checked; fill(); });
      l.appendChild(box);
      var swatch = document.createElement("span");
      swatch.style.cssText = "display:inline-block;width:10px;height:10px;margin:0 4px;" +
                             "background:" + s.colors[i];
      l.appendChild(swatch); l.appendChild(document.createTextNode(name));
      $("materials").appendChild(l);
    });
    if (s.surfaces) $("surfacerow").style.display = "block";
    $("frame").max = Math.max(state.frames - 1, 0);
    var first = Math.min(parseInt(params.get("frame") || "0", 10) || 0, state.frames - 1);
    $("frame").value = Math.max(first, 0);
    if (!state.frames) { setStatus("no frames yet"); }
    else load(Math.max(first, 0), true);
    window.setInterval(refresh, 3000);
  }

  $("frame").addEventListener("input", function () { load(parseInt(this.value, 10), false); });
  $("field").addEventListener("change", function () {
    state.field = this.value; load(state.frame, true);
  });
  ["min", "max"].forEach(function (id, k) {
    $(id).addEventListener("change", function () {
      state.range[k] = parseFloat(this.value); fill();
    });
  });
  $("auto").addEventListener("click", function () { load(state.frame, true); });
  $("size").addEventListener("input", function () { pointSizes(); draw(); });
  $("boundary").addEventListener("change", function () { walls.visible = this.checked; draw(); });
  $("surface").addEventListener("change", function () { surfaces.visible = this.checked; draw(); });
  $("bodies").addEventListener("change", function () { bodies.visible = this.checked; draw(); });
  $("play").addEventListener("click", function () {
    if (playing) { window.clearInterval(playing); playing = null; this.textContent = "play"; return; }
    this.textContent = "pause";
    playing = window.setInterval(function () {
      if (loading || !state.frames) return;
      var next = (state.frame + 1) % state.frames;
      $("frame").value = next; load(next, false);
    }, 250);
  });

  // mouse: 3D drag rotates, shift- or right-drag pans, the wheel zooms; 2D drag pans
  var drag = null;
  renderer.domElement.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  renderer.domElement.addEventListener("mousedown", function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 || summary.dim === 2 };
  });
  window.addEventListener("mouseup", function () { drag = null; });
  window.addEventListener("mousemove", function (e) {
    if (!drag || !camera) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    var h = renderer.domElement.clientHeight || window.innerHeight;
    if (drag.pan) {
      var scale = (summary.dim === 2 ? 1.2 : 2.2) * view.radius / view.zoom / h;
      var right = new THREE.Vector3(), up = new THREE.Vector3();
      camera.matrix.extractBasis(right, up, new THREE.Vector3());
      view.centre.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
    } else {
      view.theta -= dx * 0.01;
      view.phi = Math.min(Math.max(view.phi - dy * 0.01, 0.05), Math.PI - 0.05);
    }
    placeCamera(); draw();
  });
  renderer.domElement.addEventListener("wheel", function (e) {
    e.preventDefault();
    view.zoom *= Math.exp(-e.deltaY * 0.001);
    placeCamera(); draw();
  }, { passive: false });
  window.addEventListener("resize", resize);

  api("api/run").then(function (s) {
    if (s.error) { setStatus(s.error); state.errors.push(s.error); return; }
    setup(s);
  }).catch(function (e) { setStatus(String(e)); state.errors.push(String(e)); });
})();
