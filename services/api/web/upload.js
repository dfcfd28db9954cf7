// Resumable video upload (docs/service.md, the protocol `splatscan upload` speaks):
// POST /v1/scans/{id}/video/uploads, each part PUT to the URL the answer gives (a few at once),
// GET the upload for what the store holds and fresh URLs, POST …/complete.
// The upload's id is kept in localStorage under the file's name, size and modification time, so
// after a dropped connection or a page reload the same file, chosen again, sends only the parts
// the store does not hold.

export const PARALLEL = 3;        // parts on the way at once
const PART_TRIES = 4;             // a part whose connection dropped is sent again this often
const STALE_ROUNDS = 3;           // rounds of expired part URLs before giving up

export class UploadError extends Error {
  constructor(status, detail) { super(detail); this.status = status; }
}

export const resumeKey = (scanId, file) => `splatscan.upload:${scanId}:${file.name}:${file.size}:${file.lastModified}`;

async function call(token, method, url, body) {
  const headers = { Authorization: `Bearer ${token}` };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  let r;
  try { r = await fetch(url, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) }); }
  catch { throw new UploadError(0, "the connection dropped"); }
  if (r.status === 429) {  // the key's rate limit: wait as the server says, once
    await new Promise((res) => setTimeout(res, 1000 * Math.min(10, Number(r.headers.get("Retry-After")) || 1)));
    return call(token, method, url, body);
  }
  let payload = null;
  try { payload = await r.json(); } catch { /* no body */ }
  if (!r.ok) throw new UploadError(r.status, (payload && (typeof payload.detail === "string" ? payload.detail : payload.title)) || r.statusText);
  return payload;
}

// One part's bytes to its URL, with upload progress; resolves to the stored byte count, rejects
// with UploadError (status 0: the connection dropped).
function putPart(part, blob, onBytes, signal) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    let sent = 0;
    xhr.open(part.method || "PUT", part.url);
    xhr.upload.onprogress = (e) => { onBytes(e.loaded - sent); sent = e.loaded; };
    xhr.onerror = () => { onBytes(-sent); reject(new UploadError(0, "the connection dropped")); };
    xhr.onabort = () => { onBytes(-sent); reject(new UploadError(0, "stopped")); };
    xhr.onload = () => {
      onBytes(-sent);
      if (xhr.status >= 200 && xhr.status < 300) resolve(part.size);
      else {
        let d = xhr.statusText;
        try { const j = JSON.parse(xhr.responseText); d = j.detail || j.title || d; } catch { d = xhr.responseText.slice(0, 300) || d; }
        reject(new UploadError(xhr.status, d));
      }
    };
    if (signal) signal.addEventListener("abort", () => xhr.abort(), { once: true });
    xhr.send(blob);
  });
}

// Send ``file`` as the scan's video. ``onProgress({stored, inFlight, size, partsDone, partCount,
// resumed})`` after every change. Resolves to {key, bytes, partsSent, partsResumed, bytesSent}.
export async function resumableUpload({ scanId, file, token, onProgress = () => {}, parallel = PARALLEL, signal }) {
  const base = `/v1/scans/${scanId}/video/uploads`, key = resumeKey(scanId, file);
  let state = null;
  const saved = localStorage.getItem(key);
  if (saved) {
    try { state = await call(token, "GET", `${base}/${encodeURIComponent(saved)}`); }
    catch (e) { if (e.status !== 404) throw e; }
    if (!state || state.size !== file.size) { localStorage.removeItem(key); state = null; }
  }
  if (!state) {
    state = await call(token, "POST", base, { filename: file.name, size: file.size });
    localStorage.setItem(key, state.upload_id);
  }
  const partsResumed = state.parts_done.length, partCount = state.part_count;
  let stored = state.parts_done.reduce((n, p) => n + p.size, 0), partsDone = partsResumed, inFlight = 0;
  let partsSent = 0, bytesSent = 0;
  const report = () => onProgress({ stored, inFlight, size: file.size, partsDone, partCount, resumed: partsResumed });
  report();
  for (let stale = 0; state.parts.length;) {
    const queue = [...state.parts];
    let expired = false;
    const worker = async () => {
      for (let part; (part = queue.shift());) {
        const start = (part.number - 1) * state.part_size, blob = file.slice(start, start + part.size);
        for (let attempt = 1; ; attempt++) {
          try {
            await putPart(part, blob, (d) => { inFlight += d; if (d > 0) bytesSent += d; report(); }, signal);
            stored += part.size; partsDone += 1; partsSent += 1; report();
            break;
          } catch (e) {
            if (e.status === 403) { expired = true; return; }  // the URL expired: fresh ones from the GET
            if (signal && signal.aborted) throw e;
            if ((e.status === 0 || e.status >= 500) && attempt < PART_TRIES) {
              await new Promise((res) => setTimeout(res, 500 * 2 ** attempt));
              continue;
            }
            throw e;
          }
        }
      }
    };
    await Promise.all(Array.from({ length: Math.max(1, Math.min(parallel, queue.length)) }, worker));
    if (expired && ++stale > STALE_ROUNDS) throw new UploadError(403, "the store keeps refusing the part URLs (expired): check the server's clock");
    state = await call(token, "GET", `${base}/${encodeURIComponent(state.upload_id)}`);
  }
  let done;
  try { done = await call(token, "POST", `${base}/${encodeURIComponent(state.upload_id)}/complete`); }
  catch (e) {  // refused (not a video, say): the server deleted the file, nothing is left to resume
    if (e.status >= 400 && e.status < 500 && e.status !== 409) localStorage.removeItem(key);
    throw e;
  }
  localStorage.removeItem(key);
  return { key: done.key, bytes: done.bytes, partsSent, partsResumed, bytesSent, partCount };
}
