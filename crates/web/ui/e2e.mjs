// End-to-end tests of the page in a real browser: Debian's Chromium driven
// by playwright-core. Starts `tractive serve --port 0` (TRACTIVE_BIN, default
// target/release/tractive), then: the page loads, the mass and the cycle are
// changed and a run streams its plots and summary, a validation error shows
// its message at its field, the scenario goes out and back as TOML, the case
// studies and the dynamometer view give their tables and plots, the bench tab
// drives the virtual bench live (lockstep and real time, Stop), a dynamic run
// streams in parts (its time axis fixed at the cycle's length) and can be
// cancelled, results name their run and turn stale when the panel changes,
// the menus show readable names, and the page fits a phone's width. Screenshots of the main views go to
// a temporary folder, or to docs/screenshots/ with TRACTIVE_SCREENSHOTS=docs
// (a test run leaves the tracked files as they were).
import { spawn, execFileSync } from 'node:child_process';
import { readFileSync, writeFileSync, mkdirSync, mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, resolve, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '../../..');
const bin = process.env.TRACTIVE_BIN || resolve(root, 'target/release/tractive');
const shots = process.env.TRACTIVE_SCREENSHOTS === 'docs'
  ? resolve(root, 'docs/screenshots')
  : mkdtempSync(join(tmpdir(), 'tractive-screenshots-'));
mkdirSync(shots, { recursive: true });

// The vendored uPlot is the one the lock file names.
for (const f of ['uPlot.iife.min.js', 'uPlot.min.css']) {
  assert.equal(
    readFileSync(resolve(here, '../assets/vendor', f), 'utf8'),
    readFileSync(resolve(here, 'node_modules/uplot/dist', f), 'utf8'),
    `crates/web/assets/vendor/${f} differs from node_modules: run crates/web/ui/vendor.sh`,
  );
}

function startServer() {
  return new Promise((ok, fail) => {
    const server = spawn(bin, ['serve', '--port', '0'], { stdio: ['ignore', 'ignore', 'pipe'] });
    let err = '';
    const timer = setTimeout(() => fail(new Error(`the server did not start: ${err}`)), 20000);
    server.stderr.on('data', (d) => {
      err += d;
      const m = err.match(/http:\/\/(127\.0\.0\.1:\d+)\//);
      const t = err.match(/token for scripts: ([0-9a-f]+)/);
      if (m && t) {
        clearTimeout(timer);
        ok({ server, base: `http://${m[1]}`, token: t[1] });
      }
    });
    server.on('exit', (code) => fail(new Error(`the server exited (${code}): ${err}`)));
  });
}

const { server, base, token } = await startServer();

// The API as a script calls it: the server's token, a JSON body.
function api(path, options = {}) {
  const headers = Object.assign({ 'X-Tractive-Token': token }, options.body ? { 'Content-Type': 'application/json' } : {});
  return fetch(`${base}${path}`, Object.assign({}, options, { headers }));
}
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const results = [];
async function check(name, fn) {
  const t0 = Date.now();
  await fn();
  results.push(name);
  console.log(`ok - ${name} (${Date.now() - t0} ms)`);
}

try {
  const context = await browser.newContext({ viewport: { width: 1360, height: 1100 }, acceptDownloads: true });
  const page = await context.newPage();
  const problems = [];
  page.on('pageerror', (e) => problems.push(String(e)));
  // Console errors, but for the 400s the validation checks ask for.
  page.on('console', (m) => {
    if (m.type() === 'error' && !m.text().includes('status of 400')) problems.push(m.text());
  });
  // The page must not reach beyond the server.
  page.on('request', (r) => { if (!r.url().startsWith(base) && !r.url().startsWith('blob:')) problems.push(`request to ${r.url()}`); });

  // Start a run and wait for it to finish; the summary the server kept.
  async function runToDone(timeout = 30000) {
    await page.click('#start');
    await page.waitForFunction(() => document.getElementById('run-state').textContent.endsWith('done'), null, { timeout });
    const id = await page.evaluate(() => page.run.id);
    return (await api(`/api/runs/${id}/summary.json`)).json();
  }

  // The panel as the later checks expect it: the bench at 250 kg, 1.2 kg/m^3.
  async function backToBench() {
    await page.selectOption('#preset', 'bench_light_ev');
    await page.waitForFunction(() => document.getElementById('mass_kg').value === '200');
    await page.fill('#mass_kg', '250');
    await page.fill('#air_density_kg_m3', '1.2');
  }

  await check('the page loads with the bench preset on ECE-15', async () => {
    await page.goto(base + '/');
    await page.waitForSelector('body[data-ready=yes]');
    assert.equal(await page.inputValue('#preset'), 'bench_light_ev');
    assert.equal(await page.inputValue('#mass_kg'), '200');
    assert.equal(await page.inputValue('#cycle'), 'ece15');
  });

  await check('a run with a changed mass and cycle streams its plots and summary', async () => {
    await page.fill('#mass_kg', '250');
    await page.selectOption('#cycle', 'udds');
    const summary = await runToDone();
    const sent = await page.evaluate(() => scenario());
    assert.equal(sent.vehicle.mass_kg, 250);
    assert.equal(sent.cycle, 'udds');
    assert.equal(summary.cycle, 'udds');
    // UDDS is 11.99 km; the bench's 800 rpm hub motor tops out at 84 km/h,
    // so the vehicle falls behind on the freeway hill and says so.
    assert.ok(Math.abs(summary.trace_distance_km - 11.99) < 0.01, `trace ${summary.trace_distance_km}`);
    assert.ok(summary.distance_km < summary.trace_distance_km && summary.max_speed_deficit_kmh > 1);
    const cards = await page.textContent('#cards');
    assert.ok(cards.includes(summary.distance_km.toFixed(2)), cards);
    assert.ok(cards.includes(summary.energy_wh_per_km.toFixed(1)), cards);
    assert.equal(await page.locator('#plots .uplot').count(), 4);
    // Hover shows the values under the cursor in the legend.
    const legend = page.locator('#plots .uplot').first().locator('.u-legend .u-value').nth(2);
    assert.equal(await legend.textContent(), '--');
    await page.locator('#plots .uplot .u-over').first().hover({ position: { x: 300, y: 60 } });
    assert.match(await legend.textContent(), /^-?[0-9.]+$/);
    // Dragging across a plot zooms it in time.
    const over = await page.locator('#plots .uplot .u-over').first().boundingBox();
    await page.mouse.move(over.x + 100, over.y + 50);
    await page.mouse.down();
    await page.mouse.move(over.x + 300, over.y + 50, { steps: 5 });
    await page.mouse.up();
    const span = await page.evaluate(() => page.plots[0].u.scales.x.max - page.plots[0].u.scales.x.min);
    assert.ok(span < 1369 / 2, `zoomed span ${span} s`);
    await page.locator('#plots .uplot .u-over').first().dblclick();
    const points = await page.evaluate(() => page.run.data[0].length);
    assert.ok(points > 500 && points <= 1501, `${points} points`);
    // The heavier vehicle uses more than the preset's on the same cycle.
    const light = await api('/api/runs', { method: 'POST', body: JSON.stringify(Object.assign(sent, { vehicle: Object.assign(sent.vehicle, { mass_kg: 200 }) })) });
    const lid = (await light.json()).id;
    let ls;
    for (;;) {
      ls = await (await api(`/api/runs/${lid}`)).json();
      if (ls.state === 'done') break;
      await new Promise((r) => setTimeout(r, 20));
    }
    assert.ok(summary.energy_wh_per_km > ls.summary.energy_wh_per_km);
    await page.screenshot({ path: resolve(shots, 'run.png'), fullPage: true });
  });

  await check('a vehicle with a cooling loop plots its temperatures', async () => {
    await page.selectOption('#preset', 'seed002_pmsm_car');
    await page.waitForFunction(() => document.getElementById('mass_kg').value !== '250');
    await page.fill('#air_density_kg_m3', '');
    await page.selectOption('#cycle', 'udds');
    const summary = await runToDone();
    assert.equal(await page.locator('#plots .uplot').count(), 5);
    assert.equal(await page.locator('#plots .uplot .u-title').last().textContent(), 'Temperatures');
    const columns = await page.evaluate(() => page.run.data.length);
    assert.equal(columns, 12, 'motor, inverter and coolant temperatures streamed');
    // The motor's temperature streamed reaches the summary's maximum.
    const motor = await page.evaluate(() => Math.max(...page.run.data[9]));
    assert.ok(Math.abs(motor - summary.motor_max_temp_c) < 0.5, `${motor} vs ${summary.motor_max_temp_c}`);
    assert.ok((await page.textContent('#cards')).includes('max temperatures'));
    await page.screenshot({ path: resolve(shots, 'thermal.png'), fullPage: true });
    await backToBench();
  });

  await check('tyres on ice hold the van to its grip', async () => {
    await page.selectOption('#preset', 'vw_ecrafter_leaf');
    await page.waitForFunction(() => document.getElementById('mass_kg').value !== '250');
    await page.fill('#air_density_kg_m3', '');
    await page.selectOption('#cycle', 'ece15');
    assert.ok(await page.locator('#cg_height_m').isDisabled(), 'geometry waits for a surface');
    await page.selectOption('#surface', 'ice');
    // The body's geometry is required: the CLI's message says which part.
    await page.waitForFunction(() => document.querySelector('.field-error') &&
      document.querySelector('.field-error').textContent.includes('cg_height_m'));
    await page.fill('#cg_height_m', '0.254');
    await page.fill('#front_axle_to_cg_m', '1.0');
    await page.fill('#rear_axle_to_cg_m', '1.346');
    await page.waitForFunction(() => !document.querySelector('.field-error'));
    const summary = await runToDone();
    assert.ok(summary.time_traction_limited_s > 0 && summary.tyre_slip_loss_kwh > 0, JSON.stringify(summary));
    assert.ok((await page.textContent('#cards')).includes('grip-limited'));
    // The downloaded scenario carries the tyres.
    const toml = await (await api('/api/scenario.toml', { method: 'POST', body: JSON.stringify(await page.evaluate(() => scenario())) })).text();
    assert.ok(toml.includes('surface = "ice"') && toml.includes('cg_height_m = 0.254'), toml);
    await page.screenshot({ path: resolve(shots, 'tyres.png'), fullPage: true });
    await page.selectOption('#surface', '');
    await page.selectOption('#cycle', 'udds');
    await backToBench();
  });

  await check('a bad value gets the CLI message at its field', async () => {
    await page.fill('#mass_kg', '-5');
    const note = page.locator('.field-error');
    await note.waitFor({ timeout: 5000 });
    const text = await note.textContent();
    assert.ok(text.startsWith('vehicle.mass_kg'), text);
    assert.ok(await page.locator('#mass_kg.invalid').count() === 1);
    await page.screenshot({ path: resolve(shots, 'validation.png') });
    await page.fill('#cell_capacity_ah', 'lots');
    await page.fill('#mass_kg', '250');
    await page.waitForFunction(() => document.querySelector('.field-error') &&
      document.querySelector('.field-error').textContent.startsWith('vehicle.battery.cell_capacity_ah'));
    // In words, not serde's type names.
    const words = await page.textContent('.field-error');
    assert.ok(words.includes('expected a number, got the text "lots"') && !words.includes('f64'), words);
    await page.fill('#cell_capacity_ah', '60');
    await page.waitForFunction(() => !document.querySelector('.field-error'));
  });

  await check('the scenario goes out and comes back as TOML', async () => {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#download-toml')]);
    const file = await dl.path();
    const text = readFileSync(file, 'utf8');
    assert.ok(text.includes('mass_kg = 250'), text.slice(0, 400));
    await page.fill('#mass_kg', '300');
    await page.setInputFiles('#upload-toml', file);
    await page.waitForFunction(() => document.getElementById('mass_kg').value === '250');
    assert.equal(await page.inputValue('#cycle'), 'udds');
  });

  await check('the five seed-004 case studies give their table and chart', async () => {
    await page.click('#tab-cases');
    await page.click('#run-cases-bench');
    await page.waitForFunction(() => document.querySelectorAll('#cases-table tbody tr').length === 5);
    const first = await page.locator('#cases-table tbody tr').first().locator('td').allTextContents();
    assert.ok(first[0].startsWith('1'), first.join('|'));
    assert.equal(Number(first[2]), 0, 'no energy recovered with regeneration off');
    assert.equal(await page.locator('#cases-chart svg rect').count(), 5 * 3 + 3);
    await page.screenshot({ path: resolve(shots, 'cases.png'), fullPage: true });
    // Seed 002's four roads: the seed's figures beside the cases', every
    // signal overlaid, one line per road.
    await page.click('#run-cases-roads');
    await page.waitForFunction(() => document.getElementById('cases-title').textContent.includes('four roads'));
    assert.equal(await page.locator('#cases-table tbody tr').count(), 4);
    assert.ok((await page.locator('#cases-table').textContent()).includes('(source 7.1)'));
    assert.equal(await page.locator('#cases-overlay svg polyline').count(), 4);
    await page.selectOption('#cases-signal', 'coolant_temp_c');
    assert.ok((await page.locator('#cases-overlay svg').getAttribute('aria-label')).startsWith('coolant'));
    // The same cases on the vehicle of the panel.
    await page.click('#run-cases');
    await page.waitForFunction(() => document.getElementById('cases-title').textContent.includes('udds'));
    assert.equal(await page.locator('#cases-table tbody tr').count(), 5);
    // A user's own study, uploaded: three of the cases on a steeper hill.
    const own = '[base]\ncycle = "ece15"\nvehicle = { preset = "bench_light_ev" }\n' +
      '[[case]]\nname = "flat"\n[[case]]\nname = "6 % up"\nset = { "environment.grade_pct" = 6.0 }\n' +
      '[[case]]\nname = "6 % up, regen off"\nset = { "environment.grade_pct" = 6.0, "vehicle.regen.enabled" = false }\n';
    await page.setInputFiles('#upload-cases', { name: 'mine.toml', mimeType: 'text/plain', buffer: Buffer.from(own) });
    await page.waitForFunction(() => document.querySelectorAll('#cases-table tbody tr').length === 3);
    const names = await page.locator('#cases-table tbody tr td:first-child').allTextContents();
    assert.deepEqual(names, ['flat', '6 % up', '6 % up, regen off']);
    // A broken one gets its located message.
    await page.setInputFiles('#upload-cases', { name: 'bad.toml', mimeType: 'text/plain', buffer: Buffer.from('[base]\ncycle = "ece15"\nvehicle = "nope"\n[[case]]\nname = "a"\n') });
    await page.waitForFunction(() => document.getElementById('cases-state').textContent.includes('unknown'));
  });

  await check('the dynamometer view plots its references and exports them', async () => {
    await page.click('#tab-dyno');
    await page.selectOption('#cycle', 'ece15');
    await page.fill('#bench_inertia', '0.05');
    await page.click('#run-dyno');
    await page.waitForFunction(() => document.getElementById('dyno-state').textContent.includes('rows'));
    assert.equal(await page.locator('#dyno-plots .uplot').count(), 2);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#dl-dyno')]);
    const csv = readFileSync(await dl.path(), 'utf8').trim().split('\n');
    assert.equal(csv[0], 'time_s,speed_reference_rpm,motor_torque_nm,bench_inertia_torque_nm,load_torque_nm,load_power_w');
    assert.equal(csv.length, 196 + 1);
    await page.screenshot({ path: resolve(shots, 'dyno.png'), fullPage: true });
  });

  await check('the bench tab runs seed 004 on the virtual bench and sets it beside the offline run', async () => {
    await page.click('#tab-bench');
    await page.selectOption('#cycle', 'ece15');
    assert.deepEqual(await page.evaluate(() => [...document.querySelectorAll('#bench-target option')].map((o) => o.value)), ['virtual']);
    await page.check('#bench-lockstep');
    await page.click('#bench-start');
    await page.waitForFunction(() => document.getElementById('bench-state').textContent.endsWith('completed'), null, { timeout: 60000 });
    // Seed 004's Table 5 figures, live and offline, within the issue's 2 %.
    const figures = await page.evaluate(() => [...document.querySelectorAll('#bench-compare tbody tr')].map((tr) => [tr.cells[4].textContent, tr.cells[3].textContent]));
    assert.equal(figures.length, 7);
    for (const [key, diff] of figures.slice(0, 4)) assert.ok(Math.abs(parseFloat(diff)) < 2, `${key}: ${diff}`);
    assert.equal(await page.locator('#bench-plots .uplot').count(), 3);
    // The torque-speed page: the reference and the instantaneous trace.
    assert.equal(await page.locator('#bench-torque-speed polyline').count(), 2);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#bench-dl-csv')]);
    const csv = readFileSync(await dl.path(), 'utf8').trim().split('\n');
    assert.equal(csv[0], 'time_s,speed_reference_rpm,speed_rpm,acceleration_rad_per_s2,load_torque_nm,friction_torque_nm,torque_nm,current_a,voltage_v,battery_power_w,soc,distance_m,regen_allowed');
    assert.equal(csv.length, 195 * 200 + 1 + 1);
    await page.screenshot({ path: resolve(shots, 'bench.png'), fullPage: true });
  });

  await check('a real-time bench session shows its link and loop health and Stop ramps it down', async () => {
    await page.uncheck('#bench-lockstep');
    await page.click('#bench-start');
    await page.waitForFunction(() => /of 39001 periods at 200 Hz, worst lateness/.test(document.getElementById('bench-health').textContent)
      && document.getElementById('bench-progress').value > 0.005, null, { timeout: 20000 });
    assert.ok(/last reading [0-9.]+ ms ago/.test(await page.textContent('#bench-health')));
    await page.click('#bench-stop');
    await page.waitForFunction(() => document.getElementById('bench-state').textContent.endsWith('stopped by the user'), null, { timeout: 10000 });
    const events = await page.textContent('#bench-events');
    assert.ok(events.includes('load ramped to zero over 0.5 s') && events.includes('stop sent'), events);
    assert.ok((await page.textContent('#bench-compare')).includes('the offline run covers the whole cycle'));
  });

  await check('a dynamic run streams in parts and can be cancelled', async () => {
    await page.click('#tab-run');
    await page.selectOption('#mode', 'dynamic');
    await page.selectOption('#cycle', 'ece15');
    await runToDone(60000);
    const chunks = await page.evaluate(() => page.run.chunks);
    assert.ok(chunks > 1, `${chunks} chunks`);
    await page.screenshot({ path: resolve(shots, 'dynamic.png'), fullPage: true });
    await page.selectOption('#cycle', 'ftp75');
    await page.click('#start');
    // This run's rows (not the last run's full progress bar).
    await page.waitForFunction(() => page.run && page.run.data && page.run.sent.includes('"ftp75"')
      && document.getElementById('progress').value > 0.05, null, { timeout: 60000 });
    // Part way through, the time axis already spans the whole FTP-75 (1874 s).
    const axis = await page.evaluate(() => [page.plots[0].u.scales.x.min, page.plots[0].u.scales.x.max]);
    assert.deepEqual(axis, [0, 1874]);
    await page.click('#cancel');
    await page.waitForFunction(() => document.getElementById('run-state').textContent.endsWith('cancelled'), null, { timeout: 10000 });
    const progress = await page.evaluate(() => document.getElementById('progress').value);
    assert.ok(progress < 1, `progress ${progress}`);
  });

  await check('results name their run and are marked stale the moment the panel differs', async () => {
    await page.click('#tab-run');
    await page.selectOption('#mode', 'quasi-static');
    await backToBench();
    await page.selectOption('#cycle', 'ece15');
    await runToDone();
    const label = await page.textContent('#results-of');
    assert.match(label, /^Results of run \d+: Seed-004 teaching bench light EV \(250 kg\) on UN ECE-15 \(urban\)$/);
    assert.equal(await page.evaluate(() => document.getElementById('results').classList.contains('stale')), false);
    await page.fill('#mass_kg', '260');
    assert.equal(await page.evaluate(() => document.getElementById('results').classList.contains('stale')), true);
    assert.ok(await page.isVisible('#stale-note'));
    // Back to what was run: no longer stale.
    await page.fill('#mass_kg', '250');
    assert.equal(await page.evaluate(() => document.getElementById('results').classList.contains('stale')), false);
    await page.selectOption('#cycle', 'udds');
    assert.ok(await page.isVisible('#stale-note'));
    await page.selectOption('#cycle', 'ece15');
  });

  await check('every bundled scenario uploaded runs exactly as `tractive run FILE`', async () => {
    await page.click('#tab-run');
    const dir = mkdtempSync(join(tmpdir(), 'tractive-upload-'));
    // The two scenarios that name a CSV beside them, with it carried inline
    // (the server reads no file a page names; the upload carries the text).
    const inline = (name, csv) => {
      const text = readFileSync(resolve(root, 'data/scenarios', name), 'utf8')
        .replace(`cycle = "${csv}"`, `cycle = { name = "${csv}", csv = """\n${readFileSync(resolve(root, 'data/scenarios', csv), 'utf8')}""" }`);
      assert.ok(text.includes('csv = """'), `${name}: its cycle line was not found`);
      const path = join(dir, name);
      writeFileSync(path, text);
      return path;
    };
    const files = ['bench_ece15.toml', 'default.toml', 'ecrafter_tyres.toml', 'seed002_hot_day.toml', 'tesla_cabin.toml']
      .map((f) => resolve(root, 'data/scenarios', f))
      .concat([inline('hilly_commute.toml', 'hilly_commute.csv'), inline('seed003_ramp.toml', 'seed003_ramp.csv')]);
    for (const file of files) {
      await page.setInputFiles('#upload-toml', file);
      await page.waitForFunction(() => !document.querySelector('.field-error') && document.getElementById('form-error').textContent === '');
      const summary = await runToDone(120000);
      const cli = JSON.parse(execFileSync(bin, ['run', file, '--json'], { cwd: dirname(file) }).toString());
      assert.deepEqual(summary, cli, `${file}: the page's run differs from tractive run FILE`);
    }
    assert.match(await page.textContent('#kept-note'), /Kept from seed003_ramp\.toml: .*the inline cycle/);
    await page.selectOption('#mode', 'quasi-static');
    await backToBench();
    await page.selectOption('#cycle', 'ece15');
  });

  await check('ambient, initial SOC, motor, gear ratio and the cabin are in the panel', async () => {
    await page.click('#tab-run');
    // The bench's motor comes from its machine: those fields are off.
    assert.equal(await page.isDisabled('#peak_power_kw'), true);
    assert.equal(await page.isDisabled('#set_point_c'), true);
    await page.selectOption('#preset', 'nissan_leaf_2013');
    await page.waitForFunction(() => document.getElementById('peak_power_kw').value === '80');
    await page.fill('#air_density_kg_m3', '');
    await page.selectOption('#cycle', 'udds');
    const mild = await runToDone();
    await page.fill('#ambient_temp_c', '-20');
    await page.fill('#initial_soc', '0.8');
    await page.fill('#gear_ratio', '9');
    await page.fill('#peak_power_kw', '60');
    const sent = await page.evaluate(() => scenario());
    assert.equal(sent.environment.ambient_temp_c, -20);
    assert.equal(sent.vehicle.battery.initial_soc, 0.8);
    assert.equal(sent.vehicle.driveline.gear_ratio, 9);
    assert.equal(sent.vehicle.motor.peak_power_kw, 60);
    const cold = await runToDone();
    assert.equal(cold.initial_soc, 0.8);
    // Denser air at -20 C costs energy on the Leaf's physical road load.
    assert.ok(cold.energy_wh_per_km > mild.energy_wh_per_km, `${cold.energy_wh_per_km} vs ${mild.energy_wh_per_km}`);
    await page.fill('#peak_power_kw', '-5');
    await page.waitForFunction(() => document.querySelector('#peak_power_kw.invalid'));
    await page.fill('#peak_power_kw', '60');
    await page.waitForFunction(() => !document.querySelector('.field-error'));
    // A vehicle with a cabin takes its set-point.
    await page.setInputFiles('#upload-toml', resolve(root, 'data/scenarios/tesla_cabin.toml'));
    await page.waitForFunction(() => !document.getElementById('set_point_c').disabled);
    await page.fill('#ambient_temp_c', '');
    await page.fill('#ambient_temp_c', '-10');
    await page.fill('#set_point_c', '21');
    const warm = await runToDone(60000);
    await page.fill('#set_point_c', '16');
    const cool = await runToDone(60000);
    assert.ok(cool.energy_wh_per_km < warm.energy_wh_per_km, 'a lower set-point in the cold takes less heating');
    await page.fill('#ambient_temp_c', '');
    await backToBench();
    await page.selectOption('#cycle', 'ece15');
  });

  await check('a kept run is drawn under the next one', async () => {
    await page.click('#tab-run');
    await backToBench();
    await page.selectOption('#cycle', 'ece15');
    const first = await runToDone();
    const firstSpeed = await page.evaluate(() => page.run.data[2].slice());
    await page.click('#pin');
    assert.match(await page.textContent('#pin-note'), /^Run \d+ is kept/);
    await page.fill('#mass_kg', '400');
    const second = await runToDone();
    assert.ok(second.energy_wh_per_km > first.energy_wh_per_km);
    const plot = await page.evaluate(() => {
      const u = page.plots[0].u;
      return { labels: u.series.map((s) => s.label), ref: u.data[1].slice(), now: u.data[3].slice() };
    });
    assert.equal(plot.labels.length, 5);
    assert.match(plot.labels[1], /^run \d+: achieved, km\/h$/);
    // The same times (one cycle): the reference column is the first run's speed.
    assert.deepEqual(plot.ref, firstSpeed);
    assert.equal(plot.now.length, firstSpeed.length);
    await page.screenshot({ path: resolve(shots, 'overlay.png'), fullPage: true });
    await page.click('#unpin');
    await runToDone();
    assert.equal(await page.evaluate(() => page.plots[0].u.series.length), 3);
    await page.fill('#mass_kg', '250');
  });

  await check('menus show readable names and keep the ids', async () => {
    const preset = await page.evaluate(() => { const o = document.getElementById('preset').selectedOptions[0]; return [o.value, o.textContent]; });
    assert.deepEqual(preset, ['bench_light_ev', 'Seed-004 teaching bench light EV']);
    const cycle = await page.evaluate(() => { const o = document.getElementById('cycle').selectedOptions[0]; return [o.value, o.textContent]; });
    assert.deepEqual(cycle, ['ece15', 'UN ECE-15 (urban)']);
  });

  await check('at phone width the page fits the screen without sideways scrolling', async () => {
    const phone = await browser.newContext({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2 });
    const small = await phone.newPage();
    await small.goto(base + '/');
    await small.waitForSelector('body[data-ready=yes]');
    await small.click('#start');
    await small.waitForFunction(() => document.getElementById('run-state').textContent.endsWith('done'), null, { timeout: 30000 });
    for (const view of ['run', 'cases', 'dyno', 'bench']) {
      await small.click(`#tab-${view}`);
      const [scroll, client] = await small.evaluate(() => [document.documentElement.scrollWidth, document.documentElement.clientWidth]);
      assert.ok(scroll <= client, `${view}: the page is ${scroll} px wide on a ${client} px screen`);
    }
    await small.click('#tab-run');
    await small.screenshot({ path: resolve(shots, 'phone.png'), fullPage: true });
    await phone.close();
  });

  assert.deepEqual(problems, []);
  console.log(`${results.length} browser checks passed`);
} finally {
  await browser.close();
  server.kill();
}
