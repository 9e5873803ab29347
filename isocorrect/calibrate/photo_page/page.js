// isocorrect calibrate-photo: the page's interaction (points, drawing, saving).
// The numbers come from IsoPoints (points.js), the same formula as `estimate-offset --method points`.
(function () {
  "use strict";
  var C = ISO_CONFIG, P = window.IsoPoints;
  var KEYS = ["axis", "pad", "joint", "level1", "level2"];
  var LABELS = { axis: "1 Axis", pad: "2 Pad", joint: "3 Joint centre", level1: "4 Level A", level2: "5 Level B" };
  var COLORS = { axis: "#06c", pad: "#0a0", joint: "#d00", level1: "#a0a", level2: "#a0a" };
  var HELP = C.help;
  var photos = C.photos.map(function (ph) {
    var img = new Image();
    var st = { name: ph.name, sha256: ph.sha256, img: img, w: 0, h: 0,
      pts: { axis: null, pad: null, joint: null, level1: null, level2: null },
      condition: ph.condition || "rest",
      alphaMode: ph.alpha_deg !== null && ph.alpha_deg !== undefined ? "given" : (C.level ? "level" : "image"),
      alpha: ph.alpha_deg };
    img.onload = function () { st.w = img.naturalWidth; st.h = img.naturalHeight; if (st === cur()) layout(); };
    img.src = ph.data_url;
    return st;
  });
  var state = { photo: 0, active: "axis", drag: null, joint: C.joint, side: C.side,
    arm: C.arm_length_cm, precision: C.precision_px };
  var canvas = document.getElementById("canvas"), ctx = canvas.getContext("2d");
  var $ = function (id) { return document.getElementById(id); };

  function cur() { return photos[state.photo]; }
  function scale() { var ph = cur(); return ph.w ? canvas.width / ph.w : 1; }
  function defaultPrecision(ph) { return Math.max(0.5, 2 * Math.max(ph.w, ph.h) / 1000); }
  function precisionOf(ph) { return state.precision || (ph.w ? defaultPrecision(ph) : 1); }
  function needed(ph) { return ph.alphaMode === "level" ? KEYS : KEYS.slice(0, 3); }
  function complete(ph) { return needed(ph).every(function (k) { return ph.pts[k]; }); }

  function layout() {
    var ph = cur();
    if (!ph.w) return;
    var maxW = Math.max(300, Math.min(1000, $("stage").clientWidth || 1000));
    var s = Math.min(1, maxW / ph.w);
    canvas.width = Math.round(ph.w * s);
    canvas.height = Math.round(ph.h * s);
    if (!state.precision) $("precision").placeholder = defaultPrecision(ph).toFixed(2) + " (from the image)";
    update();
  }

  function pointsOf(ph) {
    var md = ph.alphaMode;
    var a = md === "given" && ph.alpha !== null && ph.alpha !== "" && isFinite(ph.alpha) ? Number(ph.alpha) : null;
    return { name: ph.name, axis: ph.pts.axis, pad: ph.pts.pad, joint: ph.pts.joint,
      level: md === "level" ? [ph.pts.level1, ph.pts.level2] : null,
      alpha_deg: a, alpha_sd_deg: 0, alpha_source: "given", side: state.side,
      condition: ph.condition, unit: "px", precision: precisionOf(ph) };
  }

  function ready() {
    return photos.filter(function (ph) {
      return complete(ph) && !(ph.alphaMode === "given" && pointsOf(ph).alpha_deg === null);
    });
  }

  function compute() {
    var list = ready().map(pointsOf), arm = Number(state.arm) / 100;
    if (!list.length || !(arm > 0)) return null;
    try { return P.calibratePoints(list, arm, null); } catch (e) { return { error: e.message }; }
  }

  function fmtIv(x, iv, k, n) { return (k * x).toFixed(n) + " [" + (k * iv[0]).toFixed(n) + ", " + (k * iv[1]).toFixed(n) + "]"; }

  function rows(label, o) {
    var n = P.numbers(o);
    return "<tr><th colspan=2>" + label + "</th></tr>" +
      "<tr><td>E</td><td>" + fmtIv(n.E, n.interval.E, 100, 2) + " %" + (n.near_zero ? " (E ≈ 0)" : "") + "</td></tr>" +
      "<tr><td>φ</td><td>" + (n.near_zero ? "no direction (E ≈ 0)" : fmtIv(n.phi_deg, n.interval.phi_deg, 1, 1) + "°") + "</td></tr>" +
      "<tr><td>d</td><td>" + fmtIv(n.d_cm, n.interval.d_cm, 1, 2) + " cm</td></tr>";
  }

  function update() {
    var res = compute(), html = "", msgs = [];
    var ph = cur(), single = null;
    if (complete(ph)) {
      try { single = P.photoOffset(pointsOf(ph), Number(state.arm) / 100); } catch (e) { msgs.push(["problem", e.message]); }
    }
    if (single) {
      html += rows("This photo (" + ph.condition + ")", single);
      html += "<tr><td>α</td><td>" + single.alpha_deg.toFixed(1) + "° ± " + (P.Z95 * single.alpha_se_deg).toFixed(1) + "° (" + single.alpha_source + ")</td></tr>";
    }
    if (res && !res.error) {
      Object.keys(res.groups).forEach(function (c) {
        var g = res.groups[c];
        html += rows("Pooled, " + c + " (" + g.photos.length + " photo" + (g.photos.length > 1 ? "s" : "") + ")" +
          (g === res.chosen ? ": the calibration" : ""), g);
      });
      res.problems.forEach(function (m) { msgs.push(["problem", m]); });
      res.warnings.forEach(function (m) { msgs.push(["warning", m]); });
    } else if (res && res.error) msgs.push(["problem", res.error]);
    $("results").innerHTML = html;
    $("messages").innerHTML = msgs.map(function (m) { return "<li class=" + m[0] + ">" + esc(m[0] + ": " + m[1]) + "</li>"; }).join("");
    var todo = needed(ph).filter(function (k) { return !ph.pts[k]; });
    $("status").textContent = todo.length ? "Click: " + HELP.points[todo[0]].title + "." :
      (ph.alphaMode === "given" && pointsOf(ph).alpha_deg === null ? "Give α for this photo." : "All points set: drag to refine.");
    buttons();
    draw(single);
  }

  function esc(s) { return String(s).replace(/[&<>]/g, function (c) { return { "&": "&amp;", "<": "&lt;", ">": "&gt;" }[c]; }); }

  function buttons() {
    var ph = cur(), box = $("point-buttons");
    box.innerHTML = "";
    needed(ph).forEach(function (k) {
      var b = document.createElement("button");
      b.type = "button"; b.className = "pt" + (k === state.active ? " active" : "") + (ph.pts[k] ? " set" : "");
      b.textContent = LABELS[k]; b.id = "pt-" + k;
      b.setAttribute("aria-pressed", k === state.active ? "true" : "false");
      b.onclick = function () { state.active = k; update(); canvas.focus(); };
      box.appendChild(b);
    });
  }

  function toScreen(p) { var s = scale(); return [p[0] * s, p[1] * s]; }

  function draw(single) {
    var ph = cur();
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (ph.w) ctx.drawImage(ph.img, 0, 0, canvas.width, canvas.height);
    var q = ph.pts;
    function line(a, b, col, dash) {
      if (!a || !b) return;
      var A = toScreen(a), B = toScreen(b);
      ctx.save(); ctx.strokeStyle = col; ctx.lineWidth = 2; ctx.setLineDash(dash || []);
      ctx.beginPath(); ctx.moveTo(A[0], A[1]); ctx.lineTo(B[0], B[1]); ctx.stroke(); ctx.restore();
    }
    line(q.axis, q.pad, COLORS.pad);
    line(q.axis, q.joint, COLORS.joint);
    if (ph.alphaMode === "level") line(q.level1, q.level2, COLORS.level1, [6, 4]);
    if (q.joint) { // the 95 % disc of the joint centre relative to the axis
      var J = toScreen(q.joint), r = P.R95_2D * precisionOf(ph) * Math.SQRT2 * scale();
      ctx.save(); ctx.strokeStyle = COLORS.joint; ctx.setLineDash([3, 3]);
      ctx.beginPath(); ctx.arc(J[0], J[1], Math.max(r, 2), 0, 2 * Math.PI); ctx.stroke(); ctx.restore();
    }
    needed(ph).forEach(function (k) {
      if (!q[k]) return;
      var S = toScreen(q[k]);
      ctx.save(); ctx.strokeStyle = k === state.active ? "#f80" : COLORS[k]; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(S[0], S[1], 7, 0, 2 * Math.PI); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(S[0] - 11, S[1]); ctx.lineTo(S[0] + 11, S[1]);
      ctx.moveTo(S[0], S[1] - 11); ctx.lineTo(S[0], S[1] + 11); ctx.stroke();
      ctx.font = "13px sans-serif"; ctx.fillStyle = "#fff"; ctx.strokeStyle = "#000"; ctx.lineWidth = 3;
      ctx.strokeText(LABELS[k].slice(2), S[0] + 10, S[1] - 10); ctx.fillText(LABELS[k].slice(2), S[0] + 10, S[1] - 10);
      ctx.restore();
    });
    if (single) {
      var n = P.numbers(single);
      var txt = "E = " + (100 * n.E).toFixed(2) + " % [" + (100 * n.interval.E[0]).toFixed(2) + ", " + (100 * n.interval.E[1]).toFixed(2) +
        "]  φ = " + (n.near_zero ? "—" : n.phi_deg.toFixed(1) + "°") + "  d = " + n.d_cm.toFixed(2) + " cm";
      ctx.save(); ctx.font = "bold 15px sans-serif"; ctx.fillStyle = "rgba(0,0,0,0.65)";
      ctx.fillRect(0, 0, ctx.measureText(txt).width + 16, 26); ctx.fillStyle = "#fff"; ctx.fillText(txt, 8, 18); ctx.restore();
    }
  }

  function eventPoint(ev) {
    var r = canvas.getBoundingClientRect(), s = scale() * r.width / canvas.width;
    return [(ev.clientX - r.left) / s, (ev.clientY - r.top) / s];
  }

  function nearest(p) {
    var ph = cur(), best = null, bd = 14 / scale();
    needed(ph).forEach(function (k) {
      if (!ph.pts[k]) return;
      var d = Math.hypot(ph.pts[k][0] - p[0], ph.pts[k][1] - p[1]);
      if (d < bd) { bd = d; best = k; }
    });
    return best;
  }

  function nextUnset() {
    var ph = cur(), todo = needed(ph).filter(function (k) { return !ph.pts[k]; });
    return todo.length ? todo[0] : state.active;
  }

  canvas.addEventListener("pointerdown", function (ev) {
    ev.preventDefault();
    canvas.focus();
    // an unset chosen point is placed where the click is, even next to another point (the
    // joint centre of a well-aligned set-up is close to the axis); otherwise a click near a
    // point grabs it, and elsewhere places the next unset point (or moves the chosen one)
    var p = eventPoint(ev), ph = cur(), hit = ph.pts[state.active] ? nearest(p) : null;
    if (hit) { state.active = hit; state.drag = hit; }
    else {
      var k = ph.pts[state.active] ? nextUnset() : state.active;
      ph.pts[k] = p; state.active = k; state.drag = k;
    }
    try { canvas.setPointerCapture(ev.pointerId); } catch (e) { /* synthetic events */ }
    update();
  });
  canvas.addEventListener("pointermove", function (ev) {
    if (!state.drag) return;
    ev.preventDefault();
    cur().pts[state.drag] = eventPoint(ev);
    update();
  });
  function endDrag() {
    if (!state.drag) return;
    state.drag = null;
    var ph = cur();
    if (ph.pts[state.active]) state.active = nextUnset();
    update();
  }
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);

  canvas.addEventListener("keydown", function (ev) {
    var ph = cur(), k = ev.key, step = ev.shiftKey ? 10 : 1;
    var n = parseInt(k, 10);
    if (n >= 1 && n <= needed(ph).length) { state.active = KEYS[n - 1]; update(); ev.preventDefault(); return; }
    var mv = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] }[k];
    if (mv) {
      var p = ph.pts[state.active] || [ph.w / 2, ph.h / 2];
      ph.pts[state.active] = [p[0] + mv[0], p[1] + mv[1]];
      ev.preventDefault(); update(); return;
    }
    if (k === "Delete" || k === "Backspace") { ph.pts[state.active] = null; ev.preventDefault(); update(); return; }
    if (k === "Enter" && ph.pts[state.active]) { state.active = nextUnset(); ev.preventDefault(); update(); return; }
    if ((k === "n" || k === "p") && photos.length > 1) {
      choosePhoto((state.photo + (k === "n" ? 1 : photos.length - 1)) % photos.length); ev.preventDefault();
    }
  });

  function choosePhoto(i) {
    state.photo = i; $("photo").value = String(i);
    var ph = cur();
    $("condition").value = ph.condition; $("alpha-mode").value = ph.alphaMode;
    $("alpha").value = ph.alpha === null || ph.alpha === undefined ? "" : ph.alpha;
    $("alpha").disabled = ph.alphaMode !== "given";
    state.active = nextUnset();
    layout();
  }

  function helpText() {
    var h = HELP.joints[state.joint];
    $("diagram").innerHTML = h.svg;
    var pts = HELP.points, out = "";
    ["axis", "pad"].forEach(function (k) { out += "<dt>" + esc(pts[k].title) + "</dt><dd>" + esc(pts[k].text) + "</dd>"; });
    out += "<dt>" + esc(pts.joint.title) + "</dt><dd>" + esc(h.landmark) + "</dd>";
    out += "<dt>" + esc(pts.level1.title) + " / B</dt><dd>" + esc(pts.level1.text) + "</dd>";
    $("point-help").innerHTML = out;
  }

  function tomlValue(v) {
    if (typeof v === "string") return JSON.stringify(v);
    if (Array.isArray(v)) return "[" + v.map(tomlValue).join(", ") + "]";
    if (typeof v === "boolean") return v ? "true" : "false";
    return String(v);
  }

  function pointsToml() {
    var lines = ["# isocorrect points file (written by the calibrate-photo page).",
      "# Image coordinates in pixels: x right, y down. Read with:",
      "#   isocorrect estimate-offset --method points THIS_FILE --arm-length-cm " + state.arm,
      "joint = " + tomlValue(state.joint), "side = " + tomlValue(state.side), 'unit = "px"',
      "arm_length_cm = " + tomlValue(Number(state.arm))];
    ready().forEach(function (ph) {
      var p = pointsOf(ph);
      lines.push("", "[[photo]]", "name = " + tomlValue(ph.name), "condition = " + tomlValue(ph.condition),
        "image_width = " + ph.w, "image_height = " + ph.h, "precision = " + tomlValue(p.precision),
        "axis = " + tomlValue(p.axis), "pad = " + tomlValue(p.pad), "joint_centre = " + tomlValue(p.joint));
      if (p.level) lines.push("level = " + tomlValue(p.level));
      if (p.alpha_deg !== null) lines.push("alpha_deg = " + tomlValue(p.alpha_deg));
    });
    return lines.join("\n") + "\n";
  }

  function download(name, text, type) {
    var a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([text], { type: type }));
    a.download = name;
    document.body.appendChild(a); a.click();
    setTimeout(function () { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  }

  function saveCalibration() {
    var res = compute();
    if (!res) { $("status").textContent = "Nothing to save: set the three points (and l_e) first."; return; }
    if (res.error) { $("status").textContent = "Cannot save: " + res.error; return; }
    if (res.problems.length && !$("force").checked) {
      $("status").textContent = "Not saved: the points cannot pin E and φ (see the problems); tick the box to save anyway.";
      return;
    }
    var inputs = {};
    ready().forEach(function (ph) { inputs[ph.name] = ph.sha256; });
    var prov = { tool: "isocorrect", version: C.version, command: "calibrate-photo (page)",
      created_utc: new Date().toISOString().replace(/\.\d+Z$/, "+00:00"), inputs: inputs,
      settings: { method: "points", arm_length_cm: Number(state.arm), side: state.side, joint: state.joint,
        condition: res.chosen.condition } };
    var doc = P.calibrationDoc(res, C.method, prov);
    download("calibration.json", JSON.stringify(doc, null, 2) + "\n", "application/json");
    $("status").textContent = "Saved calibration.json: isocorrect apply SESSION --calibration calibration.json";
  }

  // controls
  $("photo").innerHTML = photos.map(function (ph, i) { return "<option value=" + i + ">" + esc(ph.name) + "</option>"; }).join("");
  $("photo").onchange = function () { choosePhoto(Number(this.value)); };
  $("joint").value = state.joint; $("joint").onchange = function () { state.joint = this.value; helpText(); update(); };
  $("side").value = state.side; $("side").onchange = function () { state.side = this.value; update(); };
  $("arm").value = state.arm; $("arm").oninput = function () { state.arm = this.value; update(); };
  if (state.precision) $("precision").value = state.precision;
  $("precision").oninput = function () { state.precision = Number(this.value) > 0 ? Number(this.value) : null; update(); };
  $("condition").onchange = function () { cur().condition = this.value; update(); };
  $("alpha-mode").onchange = function () {
    cur().alphaMode = this.value; $("alpha").disabled = this.value !== "given";
    if (needed(cur()).indexOf(state.active) < 0) state.active = nextUnset();
    update();
  };
  $("alpha").oninput = function () { cur().alpha = this.value === "" ? null : Number(this.value); update(); };
  $("save-cal").onclick = saveCalibration;
  $("save-points").onclick = function () {
    if (!ready().length) { $("status").textContent = "Nothing to save: set the points first."; return; }
    download("points.toml", pointsToml(), "application/toml");
    $("status").textContent = "Saved points.toml";
  };
  window.addEventListener("resize", layout);
  helpText();
  choosePhoto(0);
  window.IsoPage = { photos: photos, state: state, scale: scale, compute: compute, pointsToml: pointsToml,
    ready: function () { return photos.every(function (ph) { return ph.w > 0; }); } };
})();
