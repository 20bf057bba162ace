// Calibration and recording panels. Each stays "not available" until the hub reports the
// capability (status.server.capabilities); while available it follows the hub on every
// status push (0.5 s) with one request in flight at a time.
import { el } from './forms.js';

// Runs `f` unless the previous run is still waiting for the hub.
function single(f) {
  let busy = false;
  return async (...a) => { if (busy) return; busy = true; try { await f(...a); } finally { busy = false; } };
}
const fmt = (v, d = 1) => (v === null || v === undefined || Number.isNaN(Number(v)) ? '–' : Number(v).toFixed(d));
const vec = (v, d = 3) => (Array.isArray(v) ? `(${v.map((x) => fmt(x, d)).join(', ')})` : '–');

function unavailable(box, title, what) {
  box.replaceChildren(el('h2', {}, title), el('p', { class: 'muted', dataset: { testid: 'unavailable' } }, `${what} is not available in this hub.`));
}

// Keeps a <select> of trackers in step with the status, preserving the choice.
function syncTrackerOptions(select, trackers, fallbackIndex) {
  const want = trackers.map((t) => `${t.id}:${t.name}`).join('|');
  if (select.dataset.options === want) return;
  const cur = select.value;
  select.replaceChildren(...trackers.map((t) => el('option', { value: t.id }, `${t.id} · ${t.name}`)));
  select.dataset.options = want;
  if (trackers.some((t) => String(t.id) === cur)) select.value = cur;
  else if (trackers[fallbackIndex]) select.value = String(trackers[fallbackIndex].id);
}

class CalibrationPanel {
  constructor(box, ctx) {
    this.box = box; this.ctx = ctx;
    this.ref = el('select', { name: 'reference', dataset: { testid: 'calib-reference' } });
    this.target = el('select', { name: 'target', dataset: { testid: 'calib-target' } });
    this.seconds = el('input', { type: 'number', name: 'seconds', min: 1, max: 600, step: 1, value: 8, title: 'how long to collect (s)' });
    this.startBtn = el('button', { dataset: { testid: 'calib-start' }, onclick: () => this.start() }, 'start');
    this.cancelBtn = el('button', { dataset: { testid: 'calib-cancel' }, onclick: () => this.command('cancel') }, 'cancel');
    this.applyBtn = el('button', { dataset: { testid: 'calib-apply' }, disabled: true, onclick: () => this.command('apply') }, 'apply');
    this.bar = el('progress', { max: 1, value: 0, dataset: { testid: 'calib-progress' } });
    this.stateLine = el('div', { class: 'stats', dataset: { testid: 'calib-state' } }, 'idle');
    this.quality = el('div', { class: 'quality', dataset: { testid: 'calib-quality' } });
    this.details = el('div', { class: 'stats' });
    this.applied = el('div', { class: 'stats', dataset: { testid: 'calib-applied' } });
    box.replaceChildren(el('h2', {}, 'Calibration'),
      el('p', { class: 'muted' }, 'People walk in view of both trackers; the target is moved into the reference\'s space.'),
      el('form', { onsubmit: (e) => e.preventDefault() },
        el('div', { class: 'field' }, el('label', {}, 'reference'), this.ref),
        el('div', { class: 'field' }, el('label', {}, 'target'), this.target),
        el('div', { class: 'field' }, el('label', {}, 'collect s'), this.seconds)),
      el('div', { class: 'buttons' }, this.startBtn, this.cancelBtn, this.applyBtn),
      this.bar, this.stateLine, this.quality, this.details, this.applied);
    this.poll = single(() => this.ctx.api('GET', '/api/calibration').then((r) => this.show(r), (e) => { if (e.status === 404) this.show(null); }));
  }
  async start() {
    const body = { reference: Number(this.ref.value), target: Number(this.target.value), seconds: Number(this.seconds.value) || 8 };
    try {
      await this.ctx.call('POST', '/api/calibration/start', body);
      this.applied.textContent = '';
      this.ctx.log('info', `calibration started: tracker ${body.target} into tracker ${body.reference}'s space, ${body.seconds} s`);
      this.poll();
    } catch { /* logged */ }
  }
  async command(what) {
    try {
      const r = await this.ctx.call('POST', `/api/calibration/${what}`, {});
      if (what === 'apply') {
        const t = r.transform || {};
        const saved = r.persisted ? 'saved to the config' : `NOT saved${r.persist_error ? `: ${r.persist_error}` : ''}`;
        this.applied.textContent = `applied to tracker ${r.target}: position ${vec(t.position)} m, rotation ${vec(t.rotation, 1)}° (${saved})`;
        this.ctx.log(r.persisted ? 'info' : 'warn', this.applied.textContent);
      } else this.show(null);
      this.poll();
    } catch { /* logged */ }
  }
  update(status) {
    const trackers = (status.trackers || []).filter((t) => t.kind === 'tracker');
    syncTrackerOptions(this.ref, trackers, 0);
    syncTrackerOptions(this.target, trackers, 1);
    this.poll();
  }
  // r: GET /api/calibration, or null when no calibration has been started.
  show(r) {
    this.box.dataset.state = !r ? 'idle' : r.result ? (r.result.solved ? 'solved' : 'failed') : r.collecting ? 'collecting' : 'waiting';
    if (!r) {
      this.bar.value = 0; this.stateLine.textContent = 'idle'; this.quality.replaceChildren(); this.details.textContent = '';
      this.applyBtn.disabled = true;
      return;
    }
    this.bar.value = Math.min(1, r.fraction || 0);
    const secs = `${fmt(Math.min(r.seconds, r.duration_s ?? r.seconds))} / ${fmt(r.duration_s, 0)} s`;
    this.stateLine.textContent = `${r.collecting ? 'collecting' : r.result ? 'done' : 'waiting'} ${secs} · tracker ${r.target} → ${r.reference} · samples ${r.reference_samples} / ${r.target_samples}`;
    const res = r.result;
    this.applyBtn.disabled = !(res && res.solved);
    if (!res) { this.quality.replaceChildren(); this.details.textContent = ''; return; }
    const q = res.quality || {};
    this.quality.className = `quality ${q.good ? 'good' : 'bad'}`;
    this.quality.replaceChildren(el('strong', {}, res.solved ? (q.good ? 'good' : 'poor') : 'not solved'),
      ` · residual ${fmt(res.residual_rms_m * 1000)} mm`, q.good ? '' : ` · ${q.verdict || (q.issues || []).join('; ')}`);
    const rot = res.rotation && res.rotation.euler_xyz_deg;
    this.details.textContent = `translation ${vec(res.translation)} m · rotation ${vec(rot, 1)}° · scale ${fmt(res.scale, 4)} · ` +
      `time offset ${fmt((res.time_offset_s || 0) * 1000, 0)} ms · ${res.samples} samples, ${(res.pairs || []).length} pair(s) · solved in ${fmt(res.solve_ms, 0)} ms`;
  }
}

class RecordingPanel {
  constructor(box, ctx) {
    this.box = box; this.ctx = ctx; this.lastTakes = 0;
    this.recorders = el('div', { dataset: { testid: 'recorders' } });
    this.startBtn = el('button', { class: 'rec', dataset: { testid: 'rec-start' }, onclick: () => this.command('start') }, '● record');
    this.stopBtn = el('button', { dataset: { testid: 'rec-stop' }, onclick: () => this.command('stop') }, '■ stop');
    this.takes = el('ul', { class: 'takes', dataset: { testid: 'takes' } });
    this.folders = el('div', { class: 'stats' });
    box.replaceChildren(el('h2', {}, 'Recording'), el('div', { class: 'buttons' }, this.startBtn, this.stopBtn), this.recorders,
      el('h2', {}, 'Takes', el('button', { title: 'list again', onclick: () => this.pollTakes() }, '⟳')), this.folders, this.takes);
    this.poll = single(() => this.ctx.api('GET', '/api/recording').then((r) => this.showRecorders(r), () => {}));
    this.pollTakes = single(() => this.ctx.api('GET', '/api/recording/takes').then((r) => this.showTakes(r), () => {}));
  }
  async command(what) {
    try {
      const r = await this.ctx.call('POST', `/api/recording/${what}`, {});
      for (const x of r.results || []) this.ctx.log(x.ok ? 'info' : 'error', `recording ${what}: ${x.ok ? x.file : x.error}`);
      this.showRecorders(r.status);
    } catch { /* logged */ }
    this.pollTakes();
  }
  update() {
    this.poll();
    if (performance.now() - this.lastTakes > 3000) { this.lastTakes = performance.now(); this.pollTakes(); }
  }
  showRecorders(list) {
    list = Array.isArray(list) ? list : [];
    const recording = list.some((r) => r.status && r.status.recording);
    this.box.dataset.recording = recording;
    this.startBtn.disabled = !list.length || list.every((r) => r.status && r.status.recording);
    this.stopBtn.disabled = !recording;
    const key = JSON.stringify(list);
    if (key === this.recordersKey) return;  // unchanged: keep the elements (and a click on them)
    this.recordersKey = key;
    if (!list.length) {
      this.recorders.replaceChildren(el('p', { class: 'muted' }, 'No recorder output. ',
        el('button', { dataset: { testid: 'rec-add' }, onclick: () => this.addRecorder() }, 'add recorder'),
        ' (or run with --record DIR)'));
      return;
    }
    this.recorders.replaceChildren(...list.map((r) => {
      const s = r.status || {};
      const file = (s.file || s.last_file || '').split('/').pop();
      return el('div', { class: `recorder ${s.recording ? 'on' : ''}`, dataset: { testid: 'recorder' } },
        el('span', { class: 'dot' }), el('strong', {}, s.recording ? ` REC ${fmt(s.take_seconds)} s` : ' idle'),
        el('div', { class: 'stats' }, `${r.name} · ${s.takes ?? 0} takes · ${s.frames_written ?? 0} frames · dropped ${s.frames_dropped ?? 0}${file ? ` · ${file}` : ''}`),
        s.last_error ? el('div', { class: 'stats err' }, s.last_error) : '');
    }));
  }
  async addRecorder() {
    try { await this.ctx.call('POST', '/api/outputs', { type: 'recorder' }); this.ctx.log('info', 'recorder output added'); this.poll(); } catch { /* logged */ }
  }
  showTakes(r) {
    const list = (r && r.takes) || [];
    this.folders.textContent = (r && r.folders || []).join(', ');
    list.sort((a, b) => (a.file < b.file ? 1 : -1));  // newest first (names carry the start time)
    const key = JSON.stringify(list);
    if (key === this.takesKey) return;
    this.takesKey = key;
    this.takes.replaceChildren(...(list.length ? list.map((t) => el('li', { class: 'take', title: t.error || t.file, dataset: { testid: 'take', file: t.file } },
      el('span', { class: 'name' }, t.name || t.file.split('/').pop()),
      el('span', { class: 'stats' }, t.error ? ' unreadable' : ` ${fmt(t.duration_s)} s · ${t.frames} frames${t.recovered ? ' · recovered' : ''}`),
      t.trackers && t.trackers.length ? el('button', { title: 'replay this take (adds a take tracker per recorded tracker)', dataset: { testid: 'take-play' }, onclick: () => this.play(t) }, '▶') : ''))
      : [el('li', { class: 'muted' }, 'no takes yet')]));
  }
  // Adds one take tracker per recorded tracker: they share the take's clock, so the
  // timeline drives them together.
  async play(take) {
    for (const t of take.trackers) {
      const body = { type: 'take', name: `${take.name || 'take'} · ${t.name || `tracker ${t.id}`}`, params: { file: take.file, tracker: t.id, kind: 'raw' } };
      const tr = t.transform;
      if (tr && Array.isArray(tr.position) && Array.isArray(tr.rotation) && Array.isArray(tr.scale))
        body.transform = { position: tr.position, rotation: tr.rotation, scale: tr.scale };
      try { const added = await this.ctx.call('POST', '/api/trackers', body); this.ctx.log('info', `replaying ${take.name} tracker ${t.id} as tracker ${added.id}`); } catch { return; }
    }
  }
}

export class CapabilityPanels {
  constructor(calibBox, recBox, { api, log, state, timeline }) {
    this.calibBox = calibBox; this.recBox = recBox; this.state = state; this.timeline = timeline;
    this.ctx = { api, log, call: (method, path, body) => api(method, path, body).catch((e) => { log('error', `${path}: ${e.message}${e.key ? ` (${e.key})` : ''}`); throw e; }) };
    this.capsKey = null; this.calib = null; this.rec = null;
  }
  update(status) {
    const caps = (status.server && status.server.capabilities) || {};
    const key = JSON.stringify(caps);
    if (key !== this.capsKey) {
      this.capsKey = key;
      this.calib = caps.calibration ? new CalibrationPanel(this.calibBox, this.ctx) : (unavailable(this.calibBox, 'Calibration', 'Calibration'), null);
      this.rec = caps.recording ? new RecordingPanel(this.recBox, this.ctx) : (unavailable(this.recBox, 'Recording', 'Recording'), null);
      if (this.timeline) this.timeline.setAvailable(!!caps.playback);
    }
    if (this.calib) this.calib.update(status);
    if (this.rec) this.rec.update(status);
    if (this.timeline) this.timeline.update(status);
  }
}
