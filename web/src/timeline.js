// The playback timeline under the 3D view: play/pause, seek slider with position and
// duration, loop, speed, for one playback tracker or all of them (a take of several
// trackers moves together). Driven by the status pushed over the WebSocket (each
// playback tracker's info.playback), advanced locally between pushes so the slider moves
// smoothly; the transport goes through /api/playback.
import { el } from './forms.js';

const SPEEDS = [0.1, 0.25, 0.5, 1, 1.5, 2, 4];
const STEPS = 1000;  // slider resolution

function clock(s) {
  if (!Number.isFinite(s)) return '–';
  const m = Math.floor(s / 60), r = s - m * 60;
  return `${m}:${r.toFixed(1).padStart(4, '0')}`;
}

export class Timeline {
  constructor(box, { api, log }) {
    this.box = box; this.api = api; this.log = log;
    this.sources = []; this.sample = null; this.answer = null; this.dragging = false; this.available = false;
    this.target = el('select', { dataset: { testid: 'pb-target' }, title: 'which playback tracker the controls act on' });
    this.toggle = el('button', { class: 'transport', dataset: { testid: 'pb-toggle' }, title: 'play / pause (space)', onclick: () => this.playPause() }, '▶');
    this.rewind = el('button', { class: 'transport', dataset: { testid: 'pb-rewind' }, title: 'to the start of the range', onclick: () => this.seek(0) }, '|◀');
    this.slider = el('input', { type: 'range', min: 0, max: STEPS, value: 0, step: 1, dataset: { testid: 'pb-seek' } });
    this.time = el('span', { class: 'pb-time', dataset: { testid: 'pb-time' } }, '–');
    this.loop = el('input', { type: 'checkbox', dataset: { testid: 'pb-loop' } });
    this.speed = el('select', { dataset: { testid: 'pb-speed' }, title: 'playback speed' }, SPEEDS.map((s) => el('option', { value: s }, `${s}×`)));
    this.note = el('span', { class: 'muted pb-note' });
    box.replaceChildren(el('span', { class: 'pb-title' }, 'Playback'), this.target, this.rewind, this.toggle, this.slider, this.time,
      el('label', { title: 'start again after the range end' }, this.loop, 'loop'), this.speed, this.note);

    // While the operator drags, the slider is theirs; the seek goes out when they let go.
    this.slider.addEventListener('pointerdown', () => { this.dragging = true; });
    this.slider.addEventListener('input', () => { this.dragging = true; this.showTime(this.fractionToTime(this.slider.value / STEPS)); });
    this.slider.addEventListener('change', () => { this.seek(this.slider.value / STEPS); });
    window.addEventListener('pointerup', () => { if (this.dragging) setTimeout(() => { this.dragging = false; }, 300); });
    this.loop.addEventListener('change', () => this.send('loop', { loop: this.loop.checked }));
    this.speed.addEventListener('change', () => this.send('speed', { speed: Number(this.speed.value) }));
    this.target.addEventListener('change', () => this.pick());
    window.addEventListener('keydown', (e) => {
      if (e.code !== 'Space' || !this.sources.length || e.target.closest('input,select,textarea,button')) return;
      e.preventDefault(); this.playPause();
    });
    const tick = () => { this.render(); requestAnimationFrame(tick); };
    requestAnimationFrame(tick);
    this.setAvailable(false);
  }
  setAvailable(on) {
    this.available = on;
    this.box.classList.toggle('off', !on);
    if (!on) this.note.textContent = 'Playback is not available in this hub.';
  }
  // Every status push: the playback trackers and their state.
  update(status) {
    if (!this.available) return;
    this.sources = (status.trackers || []).filter((t) => t.kind === 'tracker' && t.info && t.info.playback && Array.isArray(t.info.playback.range_s));
    const want = this.sources.map((t) => `${t.id}:${t.name}`).join('|');
    if (this.target.dataset.options !== want) {
      const cur = this.target.value;
      this.target.replaceChildren(el('option', { value: '' }, this.sources.length > 1 ? `all ${this.sources.length} sources` : 'all sources'),
        ...this.sources.map((t) => el('option', { value: t.id }, `${t.id} · ${t.name}`)));
      this.target.dataset.options = want;
      if (this.sources.some((t) => String(t.id) === cur)) this.target.value = cur;
    }
    const none = !this.sources.length;
    for (const c of [this.target, this.toggle, this.rewind, this.slider, this.loop, this.speed]) c.disabled = none;
    this.box.dataset.sources = this.sources.length;
    this.note.textContent = none ? 'No playback source: add a bvh, azure-kinect-json or take tracker, or replay a take.' : '';
    this.pick();
  }
  // The source the display follows: the chosen one, else the first.
  shown() {
    const id = this.target.value;
    return this.sources.find((t) => String(t.id) === id) || this.sources[0] || null;
  }
  pick(playback) {
    const t = this.shown();
    if (!t) { this.sample = null; return; }
    const p = playback || t.info.playback;
    // A push serialised before our last command can arrive after its answer: for a moment,
    // keep the answer's state unless the push agrees with it.
    const last = this.answer;
    if (!playback && last && last.id === t.id && performance.now() - last.at < 1000 &&
        ['paused', 'speed', 'loop'].some((k) => p[k] !== last.p[k])) return;
    this.sample = { id: t.id, p, at: performance.now() };
    this.box.dataset.paused = p.paused; this.box.dataset.ended = p.ended;
    this.toggle.textContent = p.paused || p.ended ? '▶' : '❚❚';
    this.toggle.dataset.state = p.paused || p.ended ? 'paused' : 'playing';
    if (document.activeElement !== this.loop) this.loop.checked = !!p.loop;
    if (document.activeElement !== this.speed) {
      const v = String(p.speed);
      if (![...this.speed.options].some((o) => o.value === v)) this.speed.append(el('option', { value: v }, `${v}×`));
      this.speed.value = v;
    }
  }
  // Where the shown source is now: its reported position, advanced by the time since.
  estimate() {
    const s = this.sample;
    if (!s) return NaN;
    const { p } = s, [a, b] = p.range_s;
    let t = p.position_s;
    if (!p.paused && !p.ended) t += ((performance.now() - s.at) / 1000) * (p.speed || 1);
    if (t > b) t = p.loop && b > a ? a + ((t - a) % (b - a)) : b;
    return Math.max(a, t);
  }
  fractionToTime(f) {
    const p = this.sample && this.sample.p;
    return p ? p.range_s[0] + f * (p.range_s[1] - p.range_s[0]) : NaN;
  }
  showTime(t) {
    const p = this.sample && this.sample.p;
    this.time.textContent = p ? `${clock(t - p.range_s[0])} / ${clock(p.range_s[1] - p.range_s[0])}${p.ended ? ' · ended' : ''}` : '–';
    this.time.dataset.position = Number.isFinite(t) ? t.toFixed(3) : '';
    this.time.dataset.duration = p ? String(p.duration_s) : '';
  }
  render() {
    if (!this.sample || this.dragging) return;
    const t = this.estimate(), [a, b] = this.sample.p.range_s;
    this.slider.value = String(Math.round(b > a ? ((t - a) / (b - a)) * STEPS : 0));
    this.showTime(t);
  }
  body(extra) {
    const b = { ...extra };
    if (this.target.value !== '') b.tracker = Number(this.target.value);
    return b;
  }
  // Sends a transport request; the answer's state is shown at once (before the next push).
  async send(what, extra = {}) {
    try {
      const r = await this.api('POST', `/api/playback/${what}`, this.body(extra));
      const mine = (r.trackers || []).find((t) => this.sample && t.id === this.sample.id) || (r.trackers || [])[0];
      if (mine) {
        this.answer = { id: mine.id, p: mine.playback, at: performance.now() };
        const src = this.sources.find((t) => t.id === mine.id);
        if (src) src.info.playback = mine.playback;
        this.pick(mine.playback);
      }
      return r;
    } catch (e) {
      this.log('error', `playback ${what}: ${e.message}${e.key ? ` (${e.key})` : ''}`);
      return null;
    } finally {
      if (what === 'seek') this.dragging = false;
    }
  }
  playPause() {
    const p = this.sample && this.sample.p;
    return this.send(p && !p.paused && !p.ended ? 'pause' : 'play');
  }
  seek(fraction) { return this.send('seek', { fraction: Math.max(0, Math.min(1, fraction)) }); }
}
