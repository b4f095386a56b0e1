// A small rolling line chart on a canvas: the last `windowS` seconds of one or more series.
"use strict";

class RollingChart {
  constructor(canvas, series, windowS = 60) {
    this.canvas = canvas;
    this.series = series; // [{label, color}]
    this.windowS = windowS;
    this.t = [];
    this.y = series.map(() => []);
  }

  add(t, values) {
    if (this.t.length && t < this.t[this.t.length - 1]) this.clear();
    this.t.push(t);
    values.forEach((v, i) => this.y[i].push(v));
    while (this.t.length && this.t[0] < t - this.windowS) {
      this.t.shift();
      this.y.forEach((col) => col.shift());
    }
    this.canvas.dataset.points = String(this.t.length);
    this.canvas.dataset.last = values.map((v) => (v == null ? "" : v.toFixed(4))).join(",");
  }

  clear() {
    this.t = [];
    this.y = this.series.map(() => []);
  }

  draw() {
    const c = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    const w = c.clientWidth || c.width, h = c.clientHeight || c.height;
    if (c.width !== w * ratio) { c.width = w * ratio; c.height = h * ratio; }
    const g = c.getContext("2d");
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.clearRect(0, 0, w, h);
    const left = 40, bottom = 16, top = 14;
    let lo = Infinity, hi = -Infinity;
    this.y.forEach((col) => col.forEach((v) => {
      if (v != null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }));
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-6) { hi += 0.05; lo -= 0.05; }
    const t1 = this.t.length ? this.t[this.t.length - 1] : this.windowS;
    const t0 = Math.max(0, t1 - this.windowS);
    const sx = (t) => left + ((t - t0) / Math.max(1e-6, t1 - t0)) * (w - left - 6);
    const sy = (v) => top + (1 - (v - lo) / (hi - lo)) * (h - top - bottom);
    g.strokeStyle = "#dee2e6"; g.fillStyle = "#868e96"; g.font = "10px system-ui";
    // enough decimals that the three labels differ
    const digits = Math.min(4, Math.max(0, 1 - Math.floor(Math.log10((hi - lo) / 2))));
    for (const v of [lo, (lo + hi) / 2, hi]) {
      g.beginPath(); g.moveTo(left, sy(v)); g.lineTo(w - 6, sy(v)); g.stroke();
      g.fillText(v.toFixed(digits), 2, sy(v) + 3);
    }
    g.fillText(`${t0.toFixed(0)} s`, left, h - 3);
    g.fillText(`${t1.toFixed(0)} s`, w - 40, h - 3);
    this.series.forEach((s, i) => {
      g.strokeStyle = s.color; g.lineWidth = 1.6; g.beginPath();
      let pen = false;
      this.t.forEach((t, k) => {
        const v = this.y[i][k];
        if (v == null || !isFinite(v)) { pen = false; return; }
        if (pen) g.lineTo(sx(t), sy(v)); else g.moveTo(sx(t), sy(v));
        pen = true;
      });
      g.stroke();
      g.fillStyle = s.color; g.fillText(s.label, left + 6 + i * 70, 10);
    });
  }
}
