// Live view: every stream of the session over GET /streams/{id}/live (a read-only
// WebSocket of committed batches, decimated by the server), as rolling charts.
import { api } from '../api.js';
import { page, esc, num } from '../ui.js';
import { chart } from '../chart.js';
import { onLeave } from '../context.js';

const WINDOW_S = 10;

export async function view(id) {
  const [session, streams] = await Promise.all([api('GET', `/sessions/${id}`), api('GET', `/sessions/${id}/streams`)]);
  const main = page(
    `Live: session #${session.id} (${session.activity})`,
    `<p><a href="#/sessions/${id}">← Back to the session</a> · The last ${WINDOW_S} s of every stream, as batches are committed (from the gateway or a WebSocket writer).</p>
    ${streams.length ? '' : '<p>This session has no streams yet: start <code>vibrolab gateway --session ' + id + ' --port PATH=PLACEMENT …</code>.</p>'}
    <div id="live"></div>`,
  );
  const root = main.querySelector('#live');
  const sockets = [];
  let stopped = false;
  onLeave(() => {
    stopped = true;
    sockets.forEach((s) => s.close());
  });
  for (const st of streams) {
    const section = document.createElement('section');
    section.className = 'panel live';
    section.innerHTML = `<h3>${esc(st.placement)} <span class="meta">stream #${st.id}</span>
      <span class="badge" role="status" data-state="connecting">connecting…</span></h3>
      <div class="chart"></div><p class="hint stats">waiting for data…</p>`;
    root.append(section);
    const badge = section.querySelector('.badge');
    const stats = section.querySelector('.stats');
    const data = [[], [], [], []];
    let plot = null;
    let batches = 0;
    let samples = 0;
    let pending = false;
    const draw = async () => {
      pending = false;
      if (!plot) {
        plot = await chart(section.querySelector('.chart'), { xLabel: 'time (s)', yLabel: 'm/s²', series: [{ label: 'x' }, { label: 'y' }, { label: 'z' }], data, height: 200 });
      } else plot.setData(data);
    };
    const connect = () => {
      const proto = location.protocol === 'https:' ? 'wss' : 'ws';
      const ws = new WebSocket(`${proto}://${location.host}/api/v1/streams/${st.id}/live`);
      sockets.push(ws);
      ws.onopen = () => {
        badge.dataset.state = 'open';
        badge.textContent = 'connected';
      };
      ws.onmessage = (m) => {
        let f;
        try {
          f = JSON.parse(m.data);
        } catch {
          return;
        }
        if (f.type === 'samples') {
          batches += 1;
          samples += f.samples ?? f.t_s.length;
          for (let i = 0; i < f.t_s.length; i++) {
            data[0].push(f.t_s[i]);
            data[1].push(f.x_m_s2[i]);
            data[2].push(f.y_m_s2[i]);
            data[3].push(f.z_m_s2[i]);
          }
          const last = data[0][data[0].length - 1];
          let cut = 0;
          while (cut < data[0].length && data[0][cut] < last - WINDOW_S) cut++;
          if (cut) data.forEach((a) => a.splice(0, cut));
          badge.dataset.state = 'live';
          badge.textContent = 'live';
          stats.textContent = `${batches} batches, ${samples} samples received; last batch #${f.seq} at t = ${num(last, 2)} s.`;
          if (!pending) {
            pending = true;
            requestAnimationFrame(draw);
          }
        } else if (f.type === 'lagged') {
          stats.textContent = `This view fell behind: ${f.skipped} batches skipped (the data is stored all the same).`;
        }
      };
      ws.onclose = () => {
        if (stopped) return;
        badge.dataset.state = 'closed';
        badge.textContent = 'disconnected — retrying';
        setTimeout(() => !stopped && connect(), 2000);
      };
    };
    connect();
  }
}
