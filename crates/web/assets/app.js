// tractive's page: a parameter panel that builds a scenario (JSON of the
// scenario file's shape), checks it with the server as it is typed, runs it
// with the plots filling in from the server's event stream, runs seed 004's
// case studies, computes the dynamometer's references and drives the bench
// live (the Bench tab, seed 004's HMI).
'use strict';

const $ = (id) => document.getElementById(id);

const page = {
  vehicles: [],
  cycles: {},
  base: null, // the chosen preset's (or uploaded) vehicle, keyed as in a vehicle file
  run: null, // { id, source, data, summary }
  plots: [],
  dyno: null,
  bench: null, // { id, about, at (the drawn columns' places), data, plots, source }
  validateTimer: 0,
  validateSeq: 0,
};

// Every API request carries the server's token (in the page it served) and
// this tab's name, which keeps the server's queue fair between tabs.
const TOKEN = document.querySelector('meta[name="tractive-token"]').content;
const CLIENT = (self.crypto && crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2)).slice(0, 36);

// A GET link (downloads, the event stream) with the token in its query.
function withToken(path) {
  return `${path}${path.includes('?') ? '&' : '?'}token=${TOKEN}`;
}

async function api(path, options = {}) {
  const headers = Object.assign({ 'X-Tractive-Token': TOKEN, 'X-Tractive-Client': CLIENT }, options.headers || {});
  const r = await fetch(path, Object.assign({}, options, { headers }));
  const text = await r.text();
  let body = text;
  try { body = JSON.parse(text); } catch (_) { /* CSV or TOML */ }
  return { ok: r.ok, status: r.status, body, text };
}

// A scenario or case study: JSON (an object, or text that is one) or TOML text.
// Text from a study file (a case's name) placed in markup.
function escapeHtml(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
}

function post(path, body) {
  const text = typeof body === 'string' ? body : JSON.stringify(body);
  const type = text.trimStart().startsWith('{') ? 'application/json' : 'application/toml';
  return api(path, { method: 'POST', body: text, headers: { 'Content-Type': type } });
}

function download(name, text, type) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}

// ---- the parameter panel -------------------------------------------------

// A typed value: a number when it reads as one, else the text itself, so
// the server answers with the CLI's message for that field.
function typed(id) {
  const t = $(id).value.trim();
  if (t === '') return undefined;
  const n = Number(t);
  return Number.isFinite(n) ? n : t;
}

function get(obj, path) {
  return path.split('.').reduce((o, k) => (o == null ? undefined : o[k]), obj);
}

function isPhysical(v) {
  return v && v.road_load && v.road_load.kind === 'physical';
}

// The scenario the panel describes.
function scenario() {
  const v = structuredClone(page.base);
  for (const [id, key] of [['mass_kg', 'mass_kg'], ['payload_kg', 'payload_kg'], ['wheel_radius_m', 'wheel_radius_m']]) {
    const x = typed(id);
    if (x !== undefined) v[key] = x;
  }
  if (isPhysical(v)) {
    for (const key of ['frontal_area_m2', 'crr', 'cd']) {
      const x = typed(key);
      if (x !== undefined) v.road_load[key] = x;
    }
  }
  const battery = $('battery').value;
  if (battery) v.battery = { preset: battery };
  for (const key of ['cells_in_series', 'cell_capacity_ah', 'initial_soc']) {
    const x = typed(key);
    if (x !== undefined) v.battery[key] = x;
  }
  // A motor given as a map or a loss model (not derived from a machine).
  if (v.motor) {
    for (const key of ['peak_power_kw', 'peak_torque_nm']) {
      const x = typed(key);
      if (x !== undefined) v.motor[key] = x;
    }
  }
  const ratio = typed('gear_ratio');
  if (ratio !== undefined) v.driveline = Object.assign({}, v.driveline, { gear_ratio: ratio });
  if (v.cabin) {
    const x = typed('set_point_c');
    if (x !== undefined) v.cabin.set_point_c = x;
  }
  v.regen = Object.assign({}, v.regen, { enabled: $('regen').checked });
  const surface = $('surface').value;
  if (surface) {
    v.tyres = Object.assign({}, v.tyres, { surface, driven_axle: $('driven_axle').value });
    for (const key of TYRE_GEOMETRY) {
      const x = typed(key);
      if (x === undefined) delete v.tyres[key]; else v.tyres[key] = x;
    }
  } else {
    delete v.tyres;
  }
  const aux = typed('aux_w');
  if (aux !== undefined && aux !== 0) {
    v.aux_loads = (v.aux_loads || []).concat([{ name: 'extra (page)', power_w: aux }]);
  }
  // An uploaded scenario's keys the panel has no field for are kept as the
  // file gave them (ambient, headwind, every option, an inline cycle), so
  // Start runs what `tractive run FILE` runs; the panel's fields win.
  const up = page.uploaded || {};
  const environment = structuredClone(up.environment || {});
  for (const key of ['air_density_kg_m3', 'grade_pct', 'ambient_temp_c']) {
    const x = typed(key);
    if (x === undefined) delete environment[key]; else environment[key] = x;
  }
  const inline = $('cycle').value === UPLOADED_CYCLE;
  const cycle = inline ? up.cycle : $('cycle').value;
  return {
    name: up.name || 'page',
    description: up.description || `${v.name} on ${$('cycle').value}, from the page`,
    cycle,
    vehicle: v,
    environment,
    options: Object.assign(structuredClone(up.options || {}), { mode: $('mode').value }),
  };
}

// The cycle menu's entry for a cycle an uploaded scenario carries inline.
const UPLOADED_CYCLE = '(uploaded)';

function fill(v) {
  page.base = v;
  for (const key of ['mass_kg', 'payload_kg', 'wheel_radius_m']) $(key).value = v[key];
  const physical = isPhysical(v);
  for (const key of ['frontal_area_m2', 'crr', 'cd']) {
    $(key).value = physical ? v.road_load[key] : '';
    $(key).disabled = !physical;
  }
  $('road-note').textContent = physical ? '' :
    `This vehicle's road load is a coast-down fit (${v.road_load.kind}); its coefficients stay as they are.`;
  $('battery').value = '';
  fillBattery(v.battery);
  $('regen').checked = !!(v.regen && v.regen.enabled);
  const t = v.tyres;
  $('surface').value = t ? (t.surface || 'dry_tarmac') : '';
  $('driven_axle').value = t ? t.driven_axle : 'rear';
  for (const key of TYRE_GEOMETRY) $(key).value = t ? t[key] : '';
  syncTyres();
  $('aux_w').value = '';
  $('initial_soc').value = v.battery.initial_soc ?? '';
  for (const key of ['peak_power_kw', 'peak_torque_nm']) {
    $(key).value = v.motor ? v.motor[key] : '';
    $(key).disabled = !v.motor;
  }
  $('motor-note').textContent = v.motor ? '' : "This vehicle's motor is derived from its physical machine ([vehicle.machine]); edit the machine in a scenario file.";
  $('gear_ratio').value = v.driveline.gear_ratio;
  $('set_point_c').value = v.cabin ? v.cabin.set_point_c : '';
  $('set_point_c').disabled = !v.cabin;
  $('set_point_c').placeholder = v.cabin ? '' : 'no cabin model';
  $('preset-description').textContent = v.description || '';
  markStale();
}

// The body's geometry the tyre model needs (docs/user-guide.md, [vehicle.tyres]).
const TYRE_GEOMETRY = ['cg_height_m', 'front_axle_to_cg_m', 'rear_axle_to_cg_m'];

// The geometry fields count only with a tyre model.
function syncTyres() {
  const on = $('surface').value !== '';
  for (const el of document.querySelectorAll('.tyres')) el.disabled = !on;
  $('tyres-note').textContent = on ? 'Magic Formula slip and grip on the driven axle, with its load transfer.' : '';
}

function fillBattery(b) {
  $('cells_in_series').value = b.cells_in_series;
  $('cell_capacity_ah').value = b.cell_capacity_ah;
  const cells = b.cells_in_series * (b.cells_in_parallel || 1);
  $('battery-note').textContent = `${cells} cells, ${b.cell_min_voltage_v}-${b.cell_max_voltage_v} V each` +
    ` (pack ${(b.cells_in_series * b.cell_min_voltage_v).toFixed(0)}-${(b.cells_in_series * b.cell_max_voltage_v).toFixed(0)} V)`;
}

async function choosePreset(name) {
  const r = await api(`/api/vehicles/${encodeURIComponent(name)}`);
  if (!r.ok) return showError(r.body.error);
  // Another vehicle: the uploaded file's name no longer describes the run
  // (its environment and options stay, as listed).
  if (page.uploaded) {
    delete page.uploaded.name;
    delete page.uploaded.description;
  }
  fill(r.body);
  validateSoon();
}

async function chooseBattery(name) {
  if (!name) {
    fillBattery(page.base.battery);
  } else {
    const r = await api(`/api/batteries/${encodeURIComponent(name)}`);
    if (r.ok) fillBattery(r.body);
  }
  validateSoon();
}

function showCycle() {
  const c = page.cycles[$('cycle').value];
  if (!c) return;
  const s = c.stats;
  $('cycle-stats').textContent =
    `${(s.duration_s / 60).toFixed(1)} min, ${s.distance_km.toFixed(2)} km, ${s.stops} stops, ` +
    `mean ${s.mean_speed_kmh.toFixed(1)} km/h, top ${s.max_speed_kmh.toFixed(1)} km/h`;
}

// The field an error names, marked; the message shown as the CLI words it.
function showError(e) {
  for (const el of document.querySelectorAll('.invalid')) el.classList.remove('invalid');
  for (const el of document.querySelectorAll('.field-error')) el.remove();
  const box = $('form-error');
  if (!e) {
    box.textContent = '';
    return true;
  }
  const text = e.field ? `${e.field}: ${e.message}` : e.message;
  const input = e.field && [...document.querySelectorAll('[data-path]')]
    .filter((el) => e.field === el.dataset.path || e.field.startsWith(el.dataset.path + '.') ||
      e.field.startsWith(el.dataset.path + '['))
    .sort((a, b) => b.dataset.path.length - a.dataset.path.length)[0];
  if (input) {
    input.classList.add('invalid');
    const note = document.createElement('div');
    note.className = 'field-error';
    note.textContent = text;
    input.closest('label').after(note);
    box.textContent = '';
  } else {
    box.textContent = text;
  }
  return false;
}

function validateSoon() {
  clearTimeout(page.validateTimer);
  page.validateTimer = setTimeout(validate, 200);
}

async function validate() {
  const seq = ++page.validateSeq;
  const r = await post('/api/validate', scenario());
  if (seq !== page.validateSeq) return r.ok; // a newer check is on its way
  showError(r.ok ? null : r.body.error);
  return r.ok;
}

async function downloadToml() {
  const r = await post('/api/scenario.toml', scenario());
  if (!r.ok) return showError(r.body.error);
  download('scenario.toml', r.text, 'application/toml');
}

async function uploadToml(file) {
  const text = await file.text();
  const r = await post('/api/scenario', text);
  if (!r.ok) return showError(r.body.error);
  const s = r.body;
  page.uploaded = s;
  fill(s.vehicle);
  if (page.vehicles.some((v) => v.name === s.vehicle.name)) $('preset').value = s.vehicle.name;
  const menu = $('cycle');
  for (const o of [...menu.options]) if (o.value === UPLOADED_CYCLE) o.remove();
  if (typeof s.cycle === 'string') {
    menu.value = s.cycle;
    showCycle();
  } else {
    menu.add(new Option(`${s.cycle.name || 'inline'} (from ${file.name})`, UPLOADED_CYCLE));
    menu.value = UPLOADED_CYCLE;
    $('cycle-stats').textContent = 'the cycle the uploaded file carries inline';
  }
  $('mode').value = (s.options && s.options.mode) || 'quasi-static';
  const env = s.environment || {};
  $('air_density_kg_m3').value = env.air_density_kg_m3 ?? '';
  $('grade_pct').value = env.grade_pct ?? '';
  $('ambient_temp_c').value = env.ambient_temp_c ?? '';
  // Say which of the file's keys the panel does not show but keeps.
  const kept = Object.keys(env).filter((k) => !['air_density_kg_m3', 'grade_pct', 'ambient_temp_c'].includes(k)).map((k) => `environment.${k}`)
    .concat(Object.keys(s.options || {}).filter((k) => k !== 'mode').map((k) => `options.${k}`))
    .concat(typeof s.cycle === 'string' ? [] : ['the inline cycle']);
  $('kept-note').textContent = kept.length ? `Kept from ${file.name}: ${kept.join(', ')}.` : '';
  validateSoon();
}

// ---- plots ---------------------------------------------------------------

const COLORS = { target: '#888', main: '#1f5fbf', torque: '#c0392b', soc: '#2e8b57', power: '#7b3fa0', drawn: '#d35400', recovered: '#2e8b57', net: '#222' };

function plotWidth(el) {
  return Math.max(320, el.clientWidth - 8);
}

// `span`: the time axis' fixed extent [start, end] (a run's cycle, so the
// axis stays put while the run streams in); without it, the data's.
function makePlot(el, title, series, axes, span) {
  const x = { time: false };
  // uPlot asks for the range with the data's extent when it scales itself
  // (new data, a double-click): then the fixed extent; a zoom (a drag) asks
  // with its own, which it keeps.
  if (span) {
    x.range = (u, min, max) => {
      const t = u.data[0];
      const auto = min == null || (t.length > 0 && min === t[0] && max === t[t.length - 1]);
      return auto ? span : [min, max];
    };
  }
  const opts = {
    title,
    width: plotWidth(el),
    height: 220,
    scales: { x },
    series: [{ label: 't, s' }].concat(series),
    axes: [{ label: 'time, s' }].concat(axes),
    cursor: { drag: { x: true, y: false } },
  };
  const div = document.createElement('div');
  div.className = 'plot';
  el.appendChild(div);
  const empty = opts.series.map(() => []);
  return new uPlot(opts, empty, div);
}

function line(label, stroke, scale, dash) {
  return { label, stroke, scale, width: 1.5, dash, points: { show: false } };
}

const TEMPERATURES = {
  motor_temp_c: ['motor, °C', '#c0392b'],
  inverter_temp_c: ['inverter, °C', '#7b3fa0'],
  coolant_temp_c: ['coolant, °C', '#1f5fbf'],
  cabin_temp_c: ['cabin, °C', '#2e8b57'],
};

// The run's plots for the columns its stream has (temperatures when the
// vehicle has a thermal network or a cabin).
// With a kept reference run, each plot draws it first (grey, thin, under
// the new run), its series named after it.
function withReference(series) {
  if (!page.pinned) return series;
  const ref = series.map((s) => Object.assign({}, s, {
    label: `${page.pinned.label}: ${s.label}`, stroke: '#b0b6bd', width: 1, spanGaps: true,
  }));
  return ref.concat(series.map((s) => Object.assign({}, s, { spanGaps: true })));
}

function runPlots(columns, span) {
  const el = $('plots');
  el.innerHTML = '';
  const torqueLabel = $('mode').value === 'dynamic' ? 'torque reference' : 'torque required (M_te / ratio)';
  page.plots = [
    // The reference dashed on top of what was achieved (drawn later), so it
    // shows where the two agree.
    { ref: !!page.pinned, cols: [2, 1], u: makePlot(el, 'Speed', withReference([line('achieved, km/h', COLORS.main, 'kmh'), line('target, km/h', COLORS.target, 'kmh', [6, 4])]), [{ scale: 'kmh', label: 'km/h' }], span) },
    { ref: !!page.pinned, cols: [3, 4], u: makePlot(el, 'Motor torque', withReference([line('motor, N m', COLORS.torque, 'nm'), line(`${torqueLabel}, N m`, COLORS.target, 'nm', [6, 4])]), [{ scale: 'nm', label: 'N m' }], span) },
    { ref: !!page.pinned, cols: [5, 6], u: makePlot(el, 'Battery', withReference([line('power, kW', COLORS.power, 'kw'), line('SOC, %', COLORS.soc, 'pct')]), [{ scale: 'kw', label: 'kW' }, { scale: 'pct', label: 'SOC, %', side: 1, grid: { show: false } }], span) },
    { ref: !!page.pinned, cols: [7, 8, 9], u: makePlot(el, 'Battery energy (cumulative)', withReference([line('drawn, Wh', COLORS.drawn, 'wh'), line('recovered, Wh', COLORS.recovered, 'wh'), line('net, Wh', COLORS.net, 'wh', [3, 3])]), [{ scale: 'wh', label: 'Wh' }], span) },
  ];
  const temps = columns.map((c, i) => [c, i]).filter(([c]) => TEMPERATURES[c]);
  if (temps.length) {
    page.plots.push({
      cols: temps.map(([, i]) => i),
      u: makePlot(el, 'Temperatures', temps.map(([c]) => line(TEMPERATURES[c][0], TEMPERATURES[c][1], 'c')), [{ scale: 'c', label: '°C' }], span),
    });
  }
}

// A plot's table of one run: its time, then the plot's columns. Column 9 of
// the energy plot is the net energy, computed here; the temperatures'
// indices are the stream's own (from 9 on).
function plotTable(d, p, k) {
  const net = d[7].map((x, i) => x - d[8][i]);
  return [d[0]].concat(p.cols.map((c) => (k === 3 && c === 9 ? net : d[c])));
}

function redraw() {
  const d = page.run && page.run.data;
  if (!d) return;
  page.plots.forEach((p, k) => {
    const table = plotTable(d, p, k);
    // Two runs on one time axis (uPlot.join: the union of their times).
    p.u.setData(p.ref ? uPlot.join([plotTable(page.pinned.data, p, k), table]) : table);
  });
}

// Keep the finished run as the reference the next runs are drawn over.
function pin() {
  if (!page.run || !page.run.data) return;
  page.pinned = { label: `run ${page.run.id}`, data: structuredClone(page.run.data), span: page.run.span };
  $('pin-note').textContent = `Run ${page.run.id} is kept: the next runs are drawn over it (grey).`;
  $('unpin').classList.remove('hidden');
}

function unpin() {
  page.pinned = null;
  $('pin-note').textContent = '';
  $('unpin').classList.add('hidden');
}

window.addEventListener('resize', () => {
  for (const p of page.plots.concat(page.dyno ? page.dyno.plots : [], page.bench ? page.bench.plots : [])) {
    p.u.setSize({ width: plotWidth(p.u.root.parentElement), height: 220 });
  }
});

// ---- a run -------------------------------------------------------------

function card(label, value, unit) {
  return `<div class="card"><div class="value">${value}</div><div class="unit">${unit}</div><div class="label">${label}</div></div>`;
}

function showSummary(s) {
  const f = (x, d) => (x == null ? '-' : Number(x).toFixed(d));
  $('cards').innerHTML = [
    card('distance', f(s.distance_km, 2), 'km'),
    card('consumption', f(s.energy_wh_per_km, 1), 'Wh/km'),
    card('energy drawn', f(s.battery_energy_out_kwh * 1000, 1), 'Wh'),
    card('energy recovered', f(s.battery_energy_in_kwh * 1000, 1), 'Wh'),
    card('max battery power', f(s.max_battery_power_kw, 2), 'kW'),
    card('final SOC', f(s.final_soc * 100, 1), '%'),
    card('trace miss', `${f(s.max_speed_deficit_kmh, 2)}`, `km/h max, ${f(s.time_below_trace_s, 0)} s below`),
  ].concat(s.motor_max_temp_c == null ? [] : [
    card('max temperatures', `${f(s.motor_max_temp_c, 0)} / ${f(s.coolant_max_temp_c, 0)}`, '°C motor / coolant'),
    card('time derated', f(s.time_derated_s, 0), 's'),
  ]).concat(s.tyre_slip_loss_kwh == null ? [] : [
    card('tyre slip loss', f(s.tyre_slip_loss_kwh * 1000, 1), `Wh, max slip ${f(s.max_slip_ratio * 100, 1)} %`),
    card('grip-limited', f(s.time_traction_limited_s, 0), 's'),
  ]).join('');
}

function setRunState(text) {
  $('run-state').textContent = text;
}

// What a run's results belong to: the vehicle and cycle by name, and the
// scenario exactly as sent, so that the panel can say when it no longer
// matches them.
function labelResults(id, sent) {
  const preset = page.vehicles.find((v) => v.name === $('preset').value);
  const cycle = typeof sent.cycle === 'string' ? page.cycles[sent.cycle] : undefined;
  const vehicle = preset ? preset.display_name : (sent.vehicle && sent.vehicle.name) || 'the vehicle';
  page.run.sent = JSON.stringify(sent);
  const cycleName = cycle ? cycle.display_name
    : (typeof sent.cycle === 'string' ? sent.cycle : `${sent.cycle.name || 'inline'} (uploaded)`);
  $('results-of').textContent = `Results of run ${id}: ${vehicle} (${sent.vehicle.mass_kg} kg) on ${cycleName}`;
  markStale();
}

// Results whose scenario differs from the panel's are marked stale at once.
function markStale() {
  const results = $('results');
  if (!page.run || !page.run.sent) {
    results.classList.remove('stale');
    return;
  }
  const stale = JSON.stringify(scenario()) !== page.run.sent;
  results.classList.toggle('stale', stale);
  $('stale-note').classList.toggle('hidden', !stale);
}

async function start() {
  if (page.run && page.run.source) page.run.source.close();
  setRunState('starting');
  if (!(await validate())) return setRunState('fix the parameters first');
  const sent = scenario();
  const r = await post('/api/runs', sent);
  if (!r.ok) {
    showError(r.body.error);
    return setRunState(r.status === 503 ? r.body.error.message : 'not started');
  }
  const id = r.body.id;
  page.run = { id, data: null, source: null, chunks: 0 };
  labelResults(id, sent);
  $('cards').innerHTML = '';
  $('progress').value = 0;
  for (const a of [$('dl-csv'), $('dl-json')]) a.classList.add('hidden');
  $('pin').disabled = true;
  $('cancel').disabled = false;
  $('plots').innerHTML = '';
  setRunState(`run ${id}: queued`);
  const source = new EventSource(withToken(`/api/runs/${id}/events`));
  page.run.source = source;
  source.addEventListener('running', () => setRunState(`run ${id}: running`));
  source.addEventListener('series', (ev) => {
    const m = JSON.parse(ev.data);
    if (!page.run.data) {
      page.run.data = m.columns.map(() => []);
      // The time axis spans the whole cycle from the first rows on (and a
      // kept reference's, when it is longer).
      page.run.span = [m.start_s, m.end_s];
      const span = page.pinned
        ? [Math.min(m.start_s, page.pinned.span[0]), Math.max(m.end_s, page.pinned.span[1])]
        : page.run.span;
      runPlots(m.columns, span);
    }
    page.run.chunks += 1;
    for (const row of m.rows) row.forEach((x, c) => page.run.data[c].push(x));
    $('progress').value = m.fraction;
    redraw();
  });
  const end = (text) => {
    source.close();
    $('cancel').disabled = true;
    setRunState(text);
  };
  source.addEventListener('done', (ev) => {
    const m = JSON.parse(ev.data);
    page.run.summary = m.summary;
    showSummary(m.summary);
    $('progress').value = 1;
    $('dl-csv').href = withToken(`/api/runs/${id}/timeseries.csv`);
    $('dl-json').href = withToken(`/api/runs/${id}/summary.json`);
    for (const a of [$('dl-csv'), $('dl-json')]) a.classList.remove('hidden');
    $('pin').disabled = false;
    end(`run ${id}: done`);
  });
  source.addEventListener('failed', (ev) => end(`run ${id} failed: ${JSON.parse(ev.data).error.message}`));
  source.addEventListener('cancelled', () => end(`run ${id}: cancelled`));
  source.onerror = () => { if (source.readyState === EventSource.CLOSED) end(`run ${id}: connection lost`); };
}

async function cancel() {
  if (!page.run) return;
  await api(`/api/runs/${page.run.id}`, { method: 'DELETE' });
}

// ---- case studies --------------------------------------------------------

function seedCases(base) {
  const payload = Number(base.vehicle.payload_kg) || 0;
  const flat = { 'environment.grade_pct': 0.0 };
  return {
    name: 'page_cases',
    description: `Seed-004 case studies: ${base.vehicle.name} on ${base.cycle}`,
    reference: '2 regen on, flat',
    base,
    case: [
      { name: '1 regen off, flat', set: Object.assign({ 'vehicle.regen.enabled': false }, flat) },
      { name: '2 regen on, flat', set: Object.assign({ 'vehicle.regen.enabled': true }, flat) },
      { name: '3 regen on, uphill 3 %', set: { 'vehicle.regen.enabled': true, 'environment.grade_pct': 3.0 } },
      { name: '4 regen on, downhill 3 %', set: { 'vehicle.regen.enabled': true, 'environment.grade_pct': -3.0 } },
      { name: '5 regen on, flat, +50 kg', set: Object.assign({ 'vehicle.regen.enabled': true, 'vehicle.payload_kg': payload + 50 }, flat) },
    ],
  };
}

// The cases: seed 004's on the panel's vehicle (no argument), a bundled
// study ('' and its name: bench or roads), or a case-study file's text.
async function runCases(study, example) {
  $('cases-state').textContent = 'running...';
  if (study === undefined && !(await validate())) {
    $('cases-state').textContent = 'fix the parameters first';
    return;
  }
  const path = example ? `/api/cases?example=${example}` : '/api/cases';
  const r = await post(path, study === undefined ? seedCases(scenario()) : study);
  if (!r.ok) {
    $('cases-state').textContent = r.body.error.text || r.body.error.message;
    return;
  }
  $('cases-state').textContent = `${r.body.rows.length} cases, compared with "${r.body.reference}"`;
  showCases(r.body);
}

function showCases(study) {
  $('cases-title').textContent = study.title;
  const cols = [
    ['case', 'case', null], ['total_energy_j', 'energy drawn, J', 0], ['recovered_energy_j', 'recovered, J', 0],
    ['net_energy_j', 'net, J', 0], ['max_power_w', 'max power, W', 0], ['energy_wh_per_km', 'Wh/km', 1],
    ['final_soc', 'final SOC, %', 2], ['net_energy_change_pct', 'net vs reference, %', 1],
    ['distance_km', 'distance, km', 2], ['soc_drop_pct', 'SOC drained, %', 2],
  ];
  // A source's own figures, where the study gives them, beside the case's.
  const published = cols.filter(([key]) => study.rows.some((r) => r.published && key in r.published));
  const cell = (row, [key, , d]) => {
    const x = row[key];
    if (d === null) return escapeHtml(x);
    const own = (key === 'final_soc' ? x * 100 : x).toFixed(d);
    const theirs = row.published && row.published[key];
    return published.some(([k]) => k === key) && theirs !== undefined ? `${own} (source ${theirs})` : own;
  };
  $('cases-table').innerHTML =
    `<thead><tr>${cols.map((c) => `<th>${c[1]}</th>`).join('')}</tr></thead><tbody>` +
    study.rows.map((row) => `<tr>${cols.map((c, i) => `<td class="${i ? 'num' : ''}">${cell(row, c)}</td>`).join('')}</tr>`).join('') +
    '</tbody>';
  $('cases-chart').innerHTML = barChart(study.rows);
  showOverlays(study.overlays || [], study.signals || []);
}

// The cases' runs overlaid, one signal at a time (every road's line in one
// chart); the signals, their figures and labels as the server lists them.
const OVERLAY_COLORS = ['#1f5fbf', '#d35400', '#2e8b57', '#c0392b', '#7b3fa0', '#888', '#222', '#b8860b'];

function showOverlays(overlays, signals) {
  const select = $('cases-signal');
  const shown = signals.filter((s) => overlays.some((o) => s.key in o.signals));
  const keys = shown.map((s) => s.key);
  const label = Object.fromEntries(shown.map((s) => [s.key, s.label]));
  $('cases-overlay-row').classList.toggle('hidden', keys.length === 0);
  if (keys.length === 0) {
    $('cases-overlay').innerHTML = '';
    return;
  }
  const keep = keys.includes(select.value) ? select.value : keys[0];
  // One group per figure, as the CLI's overlay figures are split.
  const figures = [...new Set(shown.map((s) => s.figure))];
  select.innerHTML = figures.map((f) => `<optgroup label="${escapeHtml(f)}">` +
    shown.filter((s) => s.figure === f).map((s) => `<option value="${s.key}">${escapeHtml(s.label)}</option>`).join('') +
    '</optgroup>').join('');
  select.value = keep;
  const draw = () => { $('cases-overlay').innerHTML = overlayChart(overlays, select.value, label[select.value]); };
  select.onchange = draw;
  draw();
}

// One signal of every case over its own time.
function overlayChart(overlays, key, label) {
  const lines = overlays.filter((o) => key in o.signals).map((o, i) => ({
    label: o.case, color: OVERLAY_COLORS[i % OVERLAY_COLORS.length], x: o.time_s, y: o.signals[key],
  }));
  return xyChart(lines, 'time (s)', label, `${label} by case`);
}

// Lines of (x, y) points as SVG polylines in one frame, each named in the
// legend; points with a missing coordinate are left out.
function xyChart(lines, xLabel, yLabel, aria) {
  const W = 760, H = 300, left = 60, right = 10, top = 30, bottom = 40;
  const finite = (v) => v.filter((x) => x != null && Number.isFinite(x));
  const xs = finite(lines.flatMap((l) => l.x)), ys = finite(lines.flatMap((l) => l.y));
  if (xs.length === 0 || ys.length === 0) return '';
  let [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  if (x1 - x0 < 1e-9) { x0 -= 1; x1 += 1; }
  let [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  if (y1 - y0 < 1e-9) { y0 -= 1; y1 += 1; }
  const px = (x) => left + (W - left - right) * (x - x0) / (x1 - x0);
  const py = (y) => top + (H - top - bottom) * (y1 - y) / (y1 - y0);
  const paths = lines.map((l) => {
    const pts = l.x.map((x, k) => [x, l.y[k]]).filter(([x, y]) => x != null && y != null)
      .map(([x, y]) => `${px(x).toFixed(1)},${py(y).toFixed(1)}`).join(' ');
    return `<polyline fill="none" stroke="${l.color}" stroke-width="1.2" points="${pts}"${l.dash ? ` stroke-dasharray="${l.dash}"` : ''}/>`;
  }).join('');
  // Legend entries side by side, each as wide as its text (about 6.5 px a
  // character at 11 px).
  let at = left + 10;
  const legend = lines.map((l) => {
    const text = `<text x="${at}" y="18" fill="${l.color}">${escapeHtml(l.label)}</text>`;
    at += 6.5 * l.label.length + 24;
    return text;
  }).join('');
  // A tick within a billionth of the span of zero reads as 0.
  const tick = (v, span) => +(Math.abs(v) < 1e-9 * span ? 0 : v).toPrecision(3);
  const ticks = [0, 0.25, 0.5, 0.75, 1].map((f) => {
    const y = y0 + f * (y1 - y0), x = x0 + f * (x1 - x0);
    return `<text x="${left - 6}" y="${py(y) + 4}" text-anchor="end">${tick(y, y1 - y0)}</text>` +
      `<text x="${px(x)}" y="${H - bottom + 16}" text-anchor="middle">${tick(x, x1 - x0)}</text>`;
  }).join('');
  return `<svg viewBox="0 0 ${W} ${H}" width="100%" font-size="11" role="img" aria-label="${escapeHtml(aria)}">` +
    `<rect x="${left}" y="${top}" width="${W - left - right}" height="${H - top - bottom}" fill="none" stroke="#ccc"/>` +
    `${paths}${legend}${ticks}<text x="${(W + left) / 2}" y="${H - 4}" text-anchor="middle">${escapeHtml(xLabel)}</text>` +
    `<text x="14" y="${(top + H - bottom) / 2}" transform="rotate(-90 14 ${(top + H - bottom) / 2})" text-anchor="middle">${escapeHtml(yLabel)}</text></svg>`;
}

// Grouped bars per case: energy drawn, recovered, net (kJ).
function barChart(rows) {
  const series = [['total_energy_j', 'drawn', COLORS.drawn], ['recovered_energy_j', 'recovered', COLORS.recovered], ['net_energy_j', 'net', COLORS.net]];
  const W = 760, H = 300, left = 60, bottom = 60, top = 30;
  const values = rows.flatMap((r) => series.map(([k]) => r[k] / 1000));
  const max = Math.max(1e-9, ...values), min = Math.min(0, ...values);
  const y = (v) => top + (H - top - bottom) * (max - v) / (max - min);
  const group = (W - left - 10) / rows.length;
  const bar = group / (series.length + 1);
  let svg = `<svg viewBox="0 0 ${W} ${H}" width="100%" role="img" aria-label="case study energies"><g font-size="11">`;
  for (let i = 0; i <= 4; i++) {
    const v = min + (max - min) * i / 4;
    svg += `<line x1="${left}" x2="${W - 10}" y1="${y(v)}" y2="${y(v)}" stroke="#ddd"/><text x="${left - 6}" y="${y(v) + 4}" text-anchor="end">${v.toFixed(0)}</text>`;
  }
  svg += `<text x="14" y="${top + (H - top - bottom) / 2}" transform="rotate(-90 14 ${top + (H - top - bottom) / 2})" text-anchor="middle">kJ</text>`;
  rows.forEach((r, i) => {
    series.forEach(([k, , color], j) => {
      const v = r[k] / 1000;
      const x = left + i * group + (j + 0.5) * bar;
      svg += `<rect x="${x}" y="${Math.min(y(v), y(0))}" width="${bar * 0.9}" height="${Math.abs(y(v) - y(0))}" fill="${color}"><title>${escapeHtml(r.case)}: ${k.replace('_j', '')} ${v.toFixed(2)} kJ</title></rect>`;
    });
    svg += `<text x="${left + (i + 0.5) * group}" y="${H - bottom + 16}" text-anchor="middle">${escapeHtml(r.case.split(',')[0])}</text>`;
    svg += `<text x="${left + (i + 0.5) * group}" y="${H - bottom + 30}" text-anchor="middle" fill="#666">${escapeHtml(r.case.split(',').slice(1).join(','))}</text>`;
  });
  series.forEach(([, label, color], j) => {
    svg += `<rect x="${left + j * 110}" y="6" width="12" height="12" fill="${color}"/><text x="${left + j * 110 + 16}" y="16">${label}</text>`;
  });
  return svg + '</g></svg>';
}

// ---- dynamometer ---------------------------------------------------------

function dynoQuery(format) {
  const j = encodeURIComponent($('bench_inertia').value.trim() || '0');
  return `/api/dyno?bench_inertia_kgm2=${j}${format ? '&format=' + format : ''}`;
}

async function runDyno() {
  $('dyno-state').textContent = 'computing...';
  const r = await post(dynoQuery(), scenario());
  if (!r.ok) {
    $('dyno-state').textContent = r.body.error ? (r.body.error.text || r.body.error.message) : r.text;
    return;
  }
  const p = r.body;
  const el = $('dyno-plots');
  el.innerHTML = '';
  const speed = makePlot(el, 'Speed reference', [line('motor shaft, rpm', COLORS.main, 'rpm')], [{ scale: 'rpm', label: 'rpm' }]);
  const torque = makePlot(el, 'Dynamometer load torque', [line('load, N m', COLORS.torque, 'nm'), line('traction motor, N m', COLORS.target, 'nm', [6, 4])], [{ scale: 'nm', label: 'N m' }]);
  speed.setData([p.time_s, p.speed_reference_rpm]);
  torque.setData([p.time_s, p.load_torque_nm, p.motor_torque_nm]);
  page.dyno = { plots: [{ u: speed }, { u: torque }] };
  const peak = (x) => Math.max(...x.map(Math.abs));
  $('dyno-state').textContent = `${p.time_s.length} rows; peak ${peak(p.speed_reference_rpm).toFixed(0)} rpm, ` +
    `${peak(p.load_torque_nm).toFixed(1)} N m, ${(peak(p.load_power_w) / 1000).toFixed(2)} kW`;
  $('dl-dyno').disabled = false;
}

async function downloadDyno() {
  const r = await post(dynoQuery('csv'), scenario());
  if (r.ok) download('dyno.csv', r.text, 'text/csv');
}

// ---- the live bench -------------------------------------------------------

// The log's columns the tab draws; their places come from the session's
// `about.columns` (tractive_bench::control::COLUMNS).
const BENCH_COLUMNS = {
  time: 'time_s', speedRef: 'speed_reference_rpm', speed: 'speed_rpm', load: 'load_torque_nm', friction: 'friction_torque_nm',
  torque: 'torque_nm', current: 'current_a', voltage: 'voltage_v', power: 'battery_power_w', soc: 'soc',
};

function benchIndices(columns) {
  return Object.fromEntries(Object.entries(BENCH_COLUMNS).map(([k, name]) => [k, columns.indexOf(name)]));
}

// The bench's settings as the query POST /api/bench takes (the CLI's
// names); empty fields keep the server's defaults.
function benchQuery() {
  const q = new URLSearchParams({ target: $('bench-target').value, rate_hz: $('bench-rate').value, inertia: $('bench-inertia-from').value });
  const put = (id, key) => { const t = $(id).value.trim(); if (t !== '') q.set(key, t); };
  put('bench-j', 'bench_inertia_kgm2');
  put('bench-max-torque', 'max_torque_nm');
  put('bench-max-speed', 'max_speed_rpm');
  put('bench-stale', 'stale_ms');
  if ($('bench-target').value === 'virtual') {
    put('bench-speed-noise', 'speed_noise_rpm');
    put('bench-torque-noise', 'torque_noise_nm');
    put('bench-delay', 'delay_ms');
    if ($('bench-lockstep').checked) q.set('pace', 'lockstep');
  }
  return `/api/bench?${q}`;
}

function syncBenchTarget() {
  const virtual = $('bench-target').value === 'virtual';
  $('bench-virtual-row').classList.toggle('hidden', !virtual);
}

function benchPlots(span, at) {
  const el = $('bench-plots');
  el.innerHTML = '';
  return [
    { cols: [at.speed, at.speedRef], u: makePlot(el, 'Shaft speed', [line('measured, rpm', COLORS.main, 'rpm'), line('reference, rpm', COLORS.target, 'rpm', [6, 4])], [{ scale: 'rpm', label: 'rpm' }], span) },
    { cols: [at.torque, at.load, at.friction], u: makePlot(el, 'Torque', [line('drive (measured), N m', COLORS.torque, 'nm'), line('load commanded, N m', COLORS.target, 'nm', [6, 4]), line('of it friction brakes, N m', COLORS.net, 'nm', [2, 2])], [{ scale: 'nm', label: 'N m' }], span) },
    { cols: [at.power, at.soc], u: makePlot(el, 'Battery', [line('power, W', COLORS.power, 'w'), line('SOC, %', COLORS.soc, 'pct')], [{ scale: 'w', label: 'W' }, { scale: 'pct', label: 'SOC, %', side: 1, grid: { show: false } }], span) },
  ];
}

function drawBench() {
  const b = page.bench;
  if (!b || !b.data) return;
  const { data: d, at } = b;
  const soc = d[at.soc].map((x) => (x == null ? null : x * 100));
  for (const p of b.plots) p.u.setData([d[at.time]].concat(p.cols.map((c) => (c === at.soc ? soc : d[c]))));
  // Seed 004's data page: the reference torque-speed (the load commanded
  // at the speed reference) and the instantaneous one (the drive's
  // measured torque at the measured speed).
  $('bench-torque-speed').innerHTML = xyChart([
    { label: 'reference (load at the speed reference)', color: COLORS.target, x: d[at.speedRef], y: d[at.load], dash: '6 4' },
    { label: 'instantaneous (measured)', color: COLORS.torque, x: d[at.speed], y: d[at.torque] },
  ], 'shaft speed (rpm)', 'torque (N m)', 'torque against speed');
}

function benchCards(m) {
  // A reading within half a last digit of zero shows as 0, not -0.
  const f = (x, d) => (x == null ? '-' : (Math.abs(x) < 0.5 * 10 ** -d ? 0 : Number(x)).toFixed(d));
  const r = m.latest, at = page.bench.at;
  $('bench-cards').innerHTML = [
    card('speed', `${f(r[at.speed], 0)}`, `rpm (reference ${f(r[at.speedRef], 0)})`),
    card('drive torque', f(r[at.torque], 1), `N m (load ${f(r[at.load], 1)})`),
    card('battery', `${f(r[at.current], 1)} A`, `${f(r[at.voltage], 1)} V`),
    card('SOC', f(r[at.soc] * 100, 1), '%'),
    card('energy drawn', f(m.energy_out_j / 3600, 2), 'Wh'),
    card('energy recovered', f(m.energy_in_j / 3600, 2), 'Wh'),
  ].join('');
  const rate = page.bench.about.rate_hz;
  $('bench-health').textContent = `Link: last reading ${f(m.heard_ms, 1)} ms ago. Loop: ${m.done} of ${m.of} periods at ${rate} Hz` +
    (page.bench.about.pace === 'lockstep' ? ' (lockstep: faster than real time)'
      : `, worst lateness over the last second ${f(m.late_max_ms, 2)} ms, ${m.missed_deadlines} deadlines missed`) + '.';
}

// The live run's figures beside the offline run's, as seed 004's Table 5.
function benchComparison(s) {
  const f = (x, key) => (x == null ? 'not measured' : key === 'final_soc' ? `${(x * 100).toFixed(2)} %` : Number(x).toFixed(key === 'distance_km' ? 3 : 0));
  const rows = (s.comparison || []).map((c) => `<tr><td>${escapeHtml(c.label)}</td><td class="num">${f(c.live, c.key)}</td><td class="num">${f(c.offline, c.key)}</td>` +
    `<td class="num">${c.difference_pct == null ? '-' : `${c.difference_pct.toFixed(2)} %`}</td><td>${c.key}</td></tr>`).join('');
  const note = s.summary.completed ? '' : `<caption class="note">The run stopped at ${s.summary.duration_s.toFixed(1)} s; the offline run covers the whole cycle.</caption>`;
  $('bench-compare').innerHTML = s.comparison
    ? `${note}<thead><tr><th>figure</th><th>live</th><th>offline</th><th>difference</th><th>key (J, W)</th></tr></thead><tbody>${rows}</tbody>`
    : `<caption class="error">No offline run to compare: ${escapeHtml(s.comparison_error)}</caption>`;
  $('bench-events').innerHTML = s.summary.events.map((e) => `<li>${escapeHtml(e)}</li>`).join('');
}

async function startBench() {
  if (page.bench && page.bench.source) page.bench.source.close();
  $('bench-state').textContent = 'starting';
  if (!(await validate())) { $('bench-state').textContent = 'fix the parameters first'; return; }
  const r = await post(benchQuery(), scenario());
  if (!r.ok) { $('bench-state').textContent = r.body.error ? r.body.error.message : r.text; return; }
  const { id, about } = r.body;
  const at = benchIndices(about.columns);
  page.bench = { id, about, at, data: about.columns.map(() => []), plots: benchPlots([0, about.duration_s], at) };
  $('bench-of').textContent = `Session ${id}: ${about.vehicle} on ${about.cycle}, ${about.bench}, ${about.rate_hz} Hz, inertia from ${about.inertia_from}.`;
  for (const el of ['bench-cards', 'bench-compare', 'bench-events', 'bench-torque-speed']) $(el).innerHTML = '';
  for (const a of [$('bench-dl-csv'), $('bench-dl-json')]) a.classList.add('hidden');
  $('bench-progress').value = 0;
  $('bench-stop').disabled = false;
  $('bench-start').disabled = true;
  $('bench-state').textContent = `session ${id}: running`;
  const source = new EventSource(withToken(`/api/bench/${id}/events`));
  page.bench.source = source;
  source.addEventListener('tick', (ev) => {
    const m = JSON.parse(ev.data);
    for (const row of m.rows) row.forEach((x, c) => page.bench.data[c].push(x));
    $('bench-progress').value = m.fraction;
    benchCards(m);
    drawBench();
  });
  const end = (text) => {
    source.close();
    $('bench-stop').disabled = true;
    $('bench-start').disabled = false;
    $('bench-state').textContent = text;
  };
  source.addEventListener('done', (ev) => {
    const s = JSON.parse(ev.data);
    benchComparison(s);
    $('bench-dl-csv').href = withToken(`/api/bench/${id}/log.csv`);
    $('bench-dl-json').href = withToken(`/api/bench/${id}/summary.json`);
    for (const a of [$('bench-dl-csv'), $('bench-dl-json')]) a.classList.remove('hidden');
    const fault = s.summary.fault;
    end(`session ${id}: ${fault ? (fault.kind === 'stopped' ? 'stopped by the user' : `stopped: ${fault.message}`) : 'completed'}`);
  });
  source.addEventListener('failed', (ev) => end(`session ${id} failed: ${JSON.parse(ev.data).error.message}`));
  source.onerror = () => { if (source.readyState === EventSource.CLOSED) end(`session ${id}: connection lost (the bench keeps its own watchdog)`); };
}

async function stopBench() {
  if (!page.bench) return;
  $('bench-state').textContent = `session ${page.bench.id}: stopping (ramping the load down)`;
  await api(`/api/bench/${page.bench.id}`, { method: 'DELETE' });
}

async function initBench() {
  const r = await api('/api/bench');
  $('bench-target').innerHTML = r.body.targets.map((t) => `<option value="${t.target}">${escapeHtml(t.label)}</option>`).join('');
  syncBenchTarget();
  $('bench-target').addEventListener('change', syncBenchTarget);
  $('bench-start').addEventListener('click', startBench);
  $('bench-stop').addEventListener('click', stopBench);
}

// ---- start ---------------------------------------------------------------

function showView(name) {
  for (const b of document.querySelectorAll('.tab')) b.classList.toggle('active', b.dataset.view === name);
  for (const v of document.querySelectorAll('.view')) v.classList.toggle('hidden', v.id !== `view-${name}`);
}

async function init() {
  const [vehicles, cycles, batteries] = await Promise.all([api('/api/vehicles'), api('/api/cycles'), api('/api/batteries')]);
  page.vehicles = vehicles.body;
  // Readable names in the menus; the ids stay the values a scenario uses.
  $('preset').innerHTML = page.vehicles.map((v) => `<option value="${v.name}" title="${v.description}">${v.display_name}</option>`).join('');
  for (const c of cycles.body) page.cycles[c.name] = c;
  $('cycle').innerHTML = cycles.body.map((c) => `<option value="${c.name}">${c.display_name}</option>`).join('');
  $('battery').innerHTML = '<option value="">the vehicle\'s own</option>' +
    batteries.body.map((b) => `<option value="${b}">${b}</option>`).join('');
  // Seed 004's bench on its cycle, as the touch panel starts.
  const first = page.vehicles.some((v) => v.name === 'bench_light_ev') ? 'bench_light_ev' : page.vehicles[0].name;
  $('preset').value = first;
  $('cycle').value = page.cycles.ece15 ? 'ece15' : cycles.body[0].name;
  $('air_density_kg_m3').value = first === 'bench_light_ev' ? '1.2' : '';
  showCycle();
  await choosePreset(first);

  $('preset').addEventListener('change', (e) => choosePreset(e.target.value));
  $('battery').addEventListener('change', (e) => chooseBattery(e.target.value));
  $('cycle').addEventListener('change', () => { showCycle(); validateSoon(); });
  for (const ev of ['input', 'change']) $('params').addEventListener(ev, markStale);
  $('surface').addEventListener('change', syncTyres);
  $('params').addEventListener('input', (e) => {
    if (!['preset', 'battery', 'upload-toml'].includes(e.target.id)) validateSoon();
  });
  $('download-toml').addEventListener('click', downloadToml);
  $('upload-toml').addEventListener('change', (e) => e.target.files[0] && uploadToml(e.target.files[0]));
  $('start').addEventListener('click', start);
  $('cancel').addEventListener('click', cancel);
  $('pin').addEventListener('click', pin);
  $('unpin').addEventListener('click', unpin);
  $('run-cases').addEventListener('click', () => runCases());
  $('run-cases-bench').addEventListener('click', () => runCases('', 'bench'));
  $('run-cases-roads').addEventListener('click', () => runCases('', 'roads'));
  $('upload-cases').addEventListener('change', async (e) => {
    if (e.target.files[0]) await runCases(await e.target.files[0].text());
    e.target.value = '';
  });
  $('run-dyno').addEventListener('click', runDyno);
  $('dl-dyno').addEventListener('click', downloadDyno);
  for (const b of document.querySelectorAll('.tab')) b.addEventListener('click', () => showView(b.dataset.view));
  await initBench();
  document.body.dataset.ready = 'yes';
}

init().catch((e) => { $('server-note').textContent = `cannot reach the server: ${e}`; });
