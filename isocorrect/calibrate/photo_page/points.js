// isocorrect: the offset from three points (axis, pad, joint centre), in JavaScript.
// The same closed form, covariance, pooling and checks as isocorrect/calibrate/points.py;
// tests/test_photo_page.py runs both on random set-ups and checks they agree.
(function (root) {
  "use strict";
  var CHI2_2_95 = -2.0 * Math.log(0.05);
  var R95_2D = Math.sqrt(CHI2_2_95);
  var Z95 = 1.959963984540054;
  var MAX_E_HALF = 0.02, MAX_PHI_HALF_DEG = 30.0, MAX_CORR = 0.95, ALPHA_CHECK_DEG = 5.0;
  var UNITS_M = { px: null, mm: 1e-3, cm: 1e-2, m: 1.0 };
  var DEG = 180.0 / Math.PI;

  function theta(v, s) { return Math.atan2(-v[1], s * v[0]); }
  function dtheta(v, s) {
    var r2 = v[0] * v[0] + v[1] * v[1];
    return [s * v[1] / r2, -s * v[0] / r2];
  }
  function fold(l) {
    while (l > Math.PI / 2) l -= Math.PI;
    while (l <= -Math.PI / 2) l += Math.PI;
    return l;
  }
  function zeros(n, m) {
    var a = [];
    for (var i = 0; i < n; i++) { a.push([]); for (var j = 0; j < m; j++) a[i].push(0); }
    return a;
  }
  function inv2(c) {
    var det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    return [[c[1][1] / det, -c[0][1] / det], [-c[1][0] / det, c[0][0] / det]];
  }
  function mulv2(a, v) { return [a[0][0] * v[0] + a[0][1] * v[1], a[1][0] * v[0] + a[1][1] * v[1]]; }
  function quad2(v, a) { var w = mulv2(a, v); return v[0] * w[0] + v[1] * w[1]; }
  function maxEig2(c) {
    var t = (c[0][0] + c[1][1]) / 2, d = (c[0][0] - c[1][1]) / 2;
    return t + Math.sqrt(d * d + c[0][1] * c[1][0]);
  }
  function sandwich(g, c) { // g c gᵀ for 2×2
    var out = zeros(2, 2);
    for (var i = 0; i < 2; i++) for (var j = 0; j < 2; j++) {
      var s = 0;
      for (var k = 0; k < 2; k++) for (var l = 0; l < 2; l++) s += g[i][k] * c[k][l] * g[j][l];
      out[i][j] = s;
    }
    return out;
  }
  function wrapDeg(x) { return ((x + 180) % 360 + 360) % 360 - 180; }

  // z = [axis x, y, pad x, y, joint x, y, level1 x, y, level2 x, y, alpha rad] (image y down)
  function offsetVector(z, mode, sign, scale) {
    var p = [z[2] - z[0], z[3] - z[1]], m = [z[4] - z[0], z[5] - z[1]];
    var pp = p[0] * p[0] + p[1] * p[1];
    if (pp === 0) throw new Error("the pad point is on the axis point: the arm has no length");
    var drho = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], rho;
    var thp = theta(p, sign), gp = dtheta(p, sign);
    if (mode === "alpha") {
      rho = z[10] - thp;
      drho[2] = -gp[0]; drho[3] = -gp[1]; drho[0] = gp[0]; drho[1] = gp[1]; drho[10] = 1;
    } else if (mode === "level") {
      var ell = [z[8] - z[6], z[9] - z[7]];
      if (!(ell[0] * ell[0] + ell[1] * ell[1] > 0)) throw new Error("the two level points coincide");
      rho = -fold(theta(ell, sign));
      var gl = dtheta(ell, sign);
      drho[8] = -gl[0]; drho[9] = -gl[1]; drho[6] = gl[0]; drho[7] = gl[1];
    } else if (mode === "image") {
      rho = 0;
    } else throw new Error("unknown mode " + mode);
    var k = scale === null ? 1 / Math.sqrt(pp) : scale;
    var c = Math.cos(rho), s = Math.sin(rho);
    var dvdm = [[k * c * sign, k * s], [k * s * sign, -k * c]]; // k R diag(sign, -1)
    var v = mulv2(dvdm, m);
    var jac = zeros(3, 11), i, j;
    for (i = 0; i < 2; i++) for (j = 0; j < 2; j++) {
      jac[i][4 + j] += dvdm[i][j];
      jac[i][j] -= dvdm[i][j];
      if (scale === null) {
        var dk = -v[i] * p[j] / pp;
        jac[i][2 + j] += dk;
        jac[i][j] -= dk;
      }
    }
    var perp = [-v[1], v[0]];
    for (i = 0; i < 2; i++) for (j = 0; j < 11; j++) jac[i][j] += perp[i] * drho[j];
    for (j = 0; j < 11; j++) jac[2][j] = drho[j];
    jac[2][2] += gp[0]; jac[2][3] += gp[1]; jac[2][0] -= gp[0]; jac[2][1] -= gp[1];
    return { out: [v[0], v[1], thp + rho], jac: jac };
  }

  function mode(pts) {
    if (pts.alpha_deg !== null && pts.alpha_deg !== undefined) return "alpha";
    return pts.level ? "level" : "image";
  }
  function vectorOf(pts) {
    var lv = pts.level || [[0, 0], [0, 0]];
    var a = mode(pts) === "alpha" ? pts.alpha_deg / DEG : 0;
    return [pts.axis[0], pts.axis[1], pts.pad[0], pts.pad[1], pts.joint[0], pts.joint[1],
      lv[0][0], lv[0][1], lv[1][0], lv[1][1], a];
  }
  function variancesOf(pts) {
    var s2 = pts.precision * pts.precision, md = mode(pts), v = [];
    for (var i = 0; i < 11; i++) v.push(i < 6 || (md === "level" && i < 10) ? s2 : 0);
    if (md === "alpha") v[10] = Math.pow((pts.alpha_sd_deg || 0) / DEG, 2);
    return v;
  }

  // An offset {v, cov_v, arm_length_m} and what follows from it.
  function numbers(o) {
    var E = Math.hypot(o.v[0], o.v[1]), phi = Math.atan2(o.v[1], o.v[0]) * DEG;
    var cov, near;
    if (E === 0) {
      cov = [[maxEig2(o.cov_v), 0], [0, Math.pow(180 / Math.sqrt(3), 2)]];
      near = true;
    } else {
      var g = [[o.v[0] / E, o.v[1] / E], [-o.v[1] / (E * E) * DEG, o.v[0] / (E * E) * DEG]];
      cov = sandwich(g, o.cov_v);
      near = quad2(o.v, inv2(o.cov_v)) < CHI2_2_95;
    }
    var e, p;
    if (near) {
      e = [0, E + R95_2D * Math.sqrt(Math.max(maxEig2(o.cov_v), 0))];
      p = [-180, 180];
    } else {
      var se = Math.sqrt(Math.max(cov[0][0], 0)), sp = Math.sqrt(Math.max(cov[1][1], 0));
      e = [Math.max(0, E - Z95 * se), E + Z95 * se];
      p = [phi - Z95 * sp, phi + Z95 * sp];
    }
    var den = Math.sqrt(Math.max(cov[0][0] * cov[1][1], 0));
    var l100 = o.arm_length_m * 100;
    return { E: E, phi_deg: phi, d_cm: E * l100, cov: cov, near_zero: near,
      interval: { E: e, phi_deg: p, d_cm: [e[0] * l100, e[1] * l100] },
      correlation: den > 0 ? cov[0][1] / den : 0 };
  }

  function photoOffset(pts, armLengthM) {
    if (!(isFinite(armLengthM) && armLengthM > 0)) throw new Error("arm length must be positive");
    var sign = pts.side === "left" ? -1 : 1, unitM = UNITS_M[pts.unit || "px"];
    var scale = unitM === null ? null : unitM / armLengthM;
    var z = vectorOf(pts), md = mode(pts), r = offsetVector(z, md, sign, scale);
    var va = variancesOf(pts), cov3 = zeros(3, 3);
    for (var i = 0; i < 3; i++) for (var j = 0; j < 3; j++) {
      var s = 0;
      for (var k = 0; k < 11; k++) s += r.jac[i][k] * va[k] * r.jac[j][k];
      cov3[i][j] = s;
    }
    var res = { name: pts.name, condition: pts.condition || "rest", v: [r.out[0], r.out[1]],
      cov_v: [[cov3[0][0], cov3[0][1]], [cov3[1][0], cov3[1][1]]], arm_length_m: armLengthM,
      alpha_deg: r.out[2] * DEG, alpha_se_deg: Math.sqrt(Math.max(cov3[2][2], 0)) * DEG,
      alpha_source: md === "alpha" ? (pts.alpha_source || "given") : md,
      precision: pts.precision, unit: pts.unit || "px", warnings: [], problems: [] };
    photoChecks(pts, z, sign, scale, armLengthM, res);
    return res;
  }

  function photoChecks(pts, z, sign, scale, armLengthM, res) {
    var side = pts.side || "right";
    if (pts.export_side && pts.export_side.toLowerCase() !== side) {
      res.problems.push(pts.name + ": the export states the " + pts.export_side.toLowerCase() +
        " side but the points are read as side = " + side + " (a lateral photo of the other " +
        "limb is mirrored): set the side");
    }
    if (mode(pts) === "alpha") {
      var modes = (pts.level ? ["level"] : []).concat(["image"]);
      modes.forEach(function (md) {
        var seen = offsetVector(z, md, sign, scale).out[2] * DEG;
        var other = offsetVector(z, md, -sign, scale).out[2] * DEG;
        var off = Math.abs(wrapDeg(seen - pts.alpha_deg)), offM = Math.abs(wrapDeg(other - pts.alpha_deg));
        var ref = md === "level" ? "the level reference" : "the image's horizontal";
        if (off > 4 * ALPHA_CHECK_DEG && offM < ALPHA_CHECK_DEG) {
          res.warnings.push(pts.name + ": the arm points as if the photo were mirrored (α " +
            pts.alpha_deg.toFixed(1) + "° stated, " + seen.toFixed(1) + "° against " + ref +
            " with side = " + side + "): is it the other side?");
        } else if (md === "level" && off > ALPHA_CHECK_DEG) {
          res.warnings.push(pts.name + ": the arm is at " + seen.toFixed(1) + "° against the " +
            "level reference but α = " + pts.alpha_deg.toFixed(1) + "° is stated: check the " +
            "time, the angle frame or the level points");
        }
      });
    }
    if (scale !== null) {
      var arm = Math.hypot(z[2] - z[0], z[3] - z[1]) * scale * armLengthM;
      var tol = Math.max(0.01 * armLengthM, 3 * pts.precision * UNITS_M[pts.unit]);
      if (Math.abs(arm - armLengthM) > tol) {
        res.warnings.push(pts.name + ": the pad is " + (100 * arm).toFixed(1) + " cm from the " +
          "axis in the points but the arm length is " + (100 * armLengthM).toFixed(1) + " cm");
      }
    }
  }

  function chi2SfEven(x, dof) {
    if (dof <= 0) return 1;
    var h = x / 2, term = 1, total = 1;
    for (var i = 1; i < dof / 2; i++) { term *= h / i; total += term; }
    return Math.exp(-h) * total;
  }

  function pool(photos) {
    var info = [[0, 0], [0, 0]], wv = [0, 0], ws = [];
    photos.forEach(function (p) {
      var w = inv2(p.cov_v), x = mulv2(w, p.v);
      ws.push(w);
      for (var i = 0; i < 2; i++) { wv[i] += x[i]; for (var j = 0; j < 2; j++) info[i][j] += w[i][j]; }
    });
    var cov = inv2(info), v = mulv2(cov, wv), chi2 = 0;
    photos.forEach(function (p, k) { chi2 += quad2([p.v[0] - v[0], p.v[1] - v[1]], ws[k]); });
    var dof = 2 * (photos.length - 1), pv = chi2SfEven(chi2, dof), widened = dof > 0 && pv < 0.05;
    if (widened) cov = [[cov[0][0] * chi2 / dof, cov[0][1] * chi2 / dof],
      [cov[1][0] * chi2 / dof, cov[1][1] * chi2 / dof]];
    var spread = 0;
    for (var i = 0; i < photos.length; i++) for (var j = i + 1; j < photos.length; j++) {
      spread = Math.max(spread, Math.hypot(photos[i].v[0] - photos[j].v[0], photos[i].v[1] - photos[j].v[1]));
    }
    return { v: v, cov_v: cov, arm_length_m: photos[0].arm_length_m, condition: photos[0].condition,
      photos: photos, chi2: chi2, dof: dof, p_value: pv, widened: widened,
      spread_cm: spread * photos[0].arm_length_m * 100 };
  }

  function calibratePoints(list, armLengthM, condition) {
    if (!list.length) throw new Error("no photos (points) given");
    var results = list.map(function (p) { return photoOffset(p, armLengthM); });
    var groups = {};
    ["rest", "effort"].forEach(function (c) {
      var g = results.filter(function (r) { return r.condition === c; });
      if (g.length) groups[c] = pool(g);
    });
    if (!condition) condition = groups.effort ? "effort" : "rest";
    if (!groups[condition]) throw new Error("no photo at " + condition);
    var out = { groups: groups, chosen: groups[condition], problems: [], warnings: [] };
    results.forEach(function (r) {
      out.problems.push.apply(out.problems, r.problems);
      out.warnings.push.apply(out.warnings, r.warnings);
    });
    resultChecks(out);
    return out;
  }

  function movementCm(out) {
    if (!out.groups.rest || !out.groups.effort) return null;
    var l = out.chosen.arm_length_m * 100;
    return [(out.groups.effort.v[0] - out.groups.rest.v[0]) * l,
      (out.groups.effort.v[1] - out.groups.rest.v[1]) * l];
  }

  function sgn(x, n) { return (x >= 0 ? "+" : "") + x.toFixed(n); }

  function resultChecks(out) {
    var o = out.chosen, n = numbers(o), iv = n.interval;
    var eHalf = 0.5 * (iv.E[1] - iv.E[0]);
    if (o.condition === "rest" && !out.groups.effort) {
      out.warnings.push("photos at rest only: they show the alignment error; the offset during " +
        "the contraction (what biases the torque) can be centimetres larger: add a photo at effort");
    }
    Object.keys(out.groups).forEach(function (c) {
      var g = out.groups[c];
      if (g.widened) out.warnings.push("the " + c + " photos disagree by more than the point " +
        "precision explains (χ² = " + g.chi2.toFixed(1) + " on " + g.dof + " dof; joint centres up " +
        "to " + g.spread_cm.toFixed(1) + " cm apart): the joint centre moves over the range; " +
        "bounds widened by ×" + Math.sqrt(g.chi2 / g.dof).toFixed(2));
    });
    var mv = movementCm(out);
    if (mv) out.warnings.push("under load the joint centre moves " + Math.hypot(mv[0], mv[1]).toFixed(1) +
      " cm (x " + sgn(mv[0], 1) + " cm, y " + sgn(mv[1], 1) + " cm) from where it is at rest");
    if (eHalf > MAX_E_HALF) out.problems.push("E is only known to ±" + eHalf.toFixed(3) + " (limit ±" +
      MAX_E_HALF + "): click the points more precisely (zoom in), or photograph closer");
    if (n.near_zero) {
      out.warnings.push("the joint centre is on the axis within the point precision: E ≈ 0 (E < " +
        iv.E[1].toFixed(4) + ", d < " + iv.d_cm[1].toFixed(2) + " cm); φ means nothing here");
    } else {
      var pHalf = 0.5 * (iv.phi_deg[1] - iv.phi_deg[0]);
      if (pHalf > MAX_PHI_HALF_DEG) out.problems.push("φ is only known to ±" + pHalf.toFixed(0) +
        "°: click more precisely");
      if (Math.abs(n.correlation) > MAX_CORR) out.problems.push("E and φ are entangled (correlation " +
        sgn(n.correlation, 3) + ")");
    }
    if (n.E > 0.25) out.warnings.push("E = " + n.E.toFixed(3) + " is outside the plausible 0–0.25 (d = " +
      n.d_cm.toFixed(1) + " cm): check the arm length, the pad point and the joint centre");
  }

  // The calibration file's content (the keys of Calibration.to_dict in schema.py).
  function calibrationDoc(out, method, provenance) {
    var o = out.chosen, n = numbers(o), phi = n.phi_deg / DEG;
    var fit = { photos: o.photos.length, condition: o.condition, chi2: o.chi2, dof: o.dof,
      p_value: o.p_value, widened: o.widened, spread_cm: o.spread_cm,
      correlation_E_phi: n.correlation, E_near_zero: n.near_zero,
      photo_names: o.photos.map(function (p) { return p.name; }),
      photo_E: o.photos.map(function (p) { return numbers(p).E; }),
      photo_phi_deg: o.photos.map(function (p) { return numbers(p).phi_deg; }),
      photo_alpha_deg: o.photos.map(function (p) { return p.alpha_deg; }) };
    var mv = movementCm(out);
    if (mv) fit.movement_effort_minus_rest_cm = mv;
    fit.point_precision = o.photos[0].precision;
    fit.point_unit = o.photos[0].unit;
    var doc = { schema_version: 1, kind: "isocorrect-calibration", method: method, E: n.E,
      phi_deg: n.phi_deg, arm_length_m: o.arm_length_m, d_cm: n.d_cm, cov: n.cov,
      angle_frame: "model", identifiable: out.problems.length === 0,
      warnings: out.problems.concat(out.warnings),
      frame: { name: "model", sign: 1.0, zero_deg: 0.0 },
      interval: { level: 0.95, method: "point-precision", E: n.interval.E,
        phi_deg: n.interval.phi_deg, d_cm: n.interval.d_cm },
      fit: fit,
      anatomy: { anterior_cm: n.d_cm * Math.cos(phi), superior_cm: n.d_cm * Math.sin(phi),
        convention: "knee set-up: +x anterior (the direction the extended shank points), +y superior" } };
    if (provenance) doc.provenance = provenance;
    return doc;
  }

  root.IsoPoints = { offsetVector: offsetVector, photoOffset: photoOffset, numbers: numbers,
    pool: pool, calibratePoints: calibratePoints, calibrationDoc: calibrationDoc,
    chi2SfEven: chi2SfEven, R95_2D: R95_2D, Z95: Z95 };
})(typeof window !== "undefined" ? window : globalThis);
