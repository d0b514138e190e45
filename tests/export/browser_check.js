// three.js in headless Chromium: for each DATASET, starts `sylva-export view DATASET
// --port 0`, opens the page in test mode (one browser for all), prints the page's report
// as one JSON line per dataset and writes its screenshot.
//   node browser_check.js SYLVA_EXPORT DATASET SCREENSHOT.png [DATASET SCREENSHOT.png ...]
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');
const { startServer } = require('./view_server');
const { chromium } = require('playwright-core');

(async () => {
  const [exe, ...rest] = process.argv.slice(2);
  const jobs = [];
  for (let i = 0; i + 1 < rest.length; i += 2) jobs.push({ dataset: rest[i], shot: rest[i + 1] });
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'sylva-chromium-'));
  const servers = [];
  let context;
  try {
    // A fresh profile per run (playwright passes it as --user-data-dir).
    context = await chromium.launchPersistentContext(profile, {
      viewport: { width: 800, height: 500 },
      executablePath: process.env.SYLVA_CHROMIUM || '/usr/bin/chromium',
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
             '--disable-background-networking', '--disable-component-update', '--disable-sync',
             '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
    });
    for (const job of jobs) {
      const s = startServer(exe, job.dataset);
      servers.push(s.server);
      const url = await s.url;
      const page = await context.newPage();
      const logs = [];
      page.on('console', (m) => logs.push(`${m.type()}: ${m.text()}`));
      page.on('pageerror', (e) => logs.push(`pageerror: ${e.message}`));
      const outside = [];
      page.on('request', (r) => {
        const u = r.url();
        if (!u.startsWith(url) && !u.startsWith('blob:') && !u.startsWith('data:')) outside.push(u);
      });
      await page.goto(url + '?test=1');
      await page.waitForFunction(() => window.__sylva && window.__sylva.ready, null, { timeout: 180000 });
      const report = await page.evaluate(() => window.__sylva);
      await page.screenshot({ path: job.shot });
      report.dataset = job.dataset;
      report.outsideRequests = outside;
      report.logs = logs.filter((l) => l.startsWith('error') || l.startsWith('pageerror'));
      console.log(JSON.stringify(report));
      await page.close();
    }
  } finally {
    // The profile goes even when the browser fails to close: nothing in it helps a failure.
    try {
      if (context) await context.close();
    } finally {
      for (const s of servers) s.kill('SIGTERM');
      fs.rmSync(profile, { recursive: true, force: true });
    }
  }
})().catch((e) => { console.error(e); process.exit(1); });
