// av2-import SCENARIO_DIR OUT.scenario
// av2-import --all SPLIT_DIR OUT_DIR      (every scenario directory of a split, one call)
//
// Converts one Argoverse 2 motion-forecasting scenario (scenario_<id>.parquet and
// log_map_archive_<id>.json in SCENARIO_DIR) into the project's line-oriented
// scenario file (docs/scenario_format.md). Lane centerlines are computed as av2's
// compute_midpoint_line(left, right, num_interp_pts=20) (centerline.mjs).
// Run it through the `av2-import` wrapper, which installs the npm dependencies.

import fs from 'node:fs'
import path from 'node:path'
import { pathToFileURL } from 'node:url'
import { parquetMetadata, parquetReadObjects } from 'hyparquet'
import { compressors } from 'hyparquet-compressors'
import { CenterlineError, computeMidpointLine } from './centerline.mjs'

const FORMAT_VERSION = 1
const LANE_POINTS = 20
const MAX_LINE = 255
const OBJECT_TYPES = ['vehicle', 'pedestrian', 'motorcyclist', 'cyclist', 'bus', 'static',
  'background', 'construction', 'riderless_bicycle', 'unknown']
const LANE_TYPES = ['VEHICLE', 'BIKE', 'BUS']
const FOCAL_CATEGORY = 3
const SCORED_CATEGORY = 2
const AV_ID = 'AV'
const TIMESTEP_S = 0.1 // AV2 motion forecasting: 10 Hz
const INT64_MAX = (1n << 63n) - 1n

// column -> accepted parquet physical types
const COLUMNS = {
  observed: ['BOOLEAN'],
  track_id: ['BYTE_ARRAY'],
  object_type: ['BYTE_ARRAY'],
  object_category: ['INT64', 'INT32'],
  timestep: ['INT64', 'INT32'],
  position_x: ['DOUBLE'],
  position_y: ['DOUBLE'],
  heading: ['DOUBLE'],
  velocity_x: ['DOUBLE'],
  velocity_y: ['DOUBLE'],
  scenario_id: ['BYTE_ARRAY'],
  start_timestamp: ['DOUBLE', 'INT64'],
  end_timestamp: ['DOUBLE', 'INT64'],
  num_timestamps: ['INT64', 'INT32'],
  focal_track_id: ['BYTE_ARRAY'],
  city: ['BYTE_ARRAY'],
  map_id: ['INT64', 'INT32'],
}
const SCENARIO_CONSTANTS = ['scenario_id', 'start_timestamp', 'end_timestamp', 'num_timestamps',
  'focal_track_id', 'city', 'map_id']

export class ImportError extends Error {}

function fail(msg) {
  throw new ImportError(msg)
}

// Shortest decimal that reads back as the same float64 (strtod / from_chars / float()).
function fmtFloat(x, what) {
  if (typeof x !== 'number' || !Number.isFinite(x)) fail(`${what}: not a finite number (${x})`)
  if (Object.is(x, -0)) return '-0'
  return String(x)
}

// A token of the format: 1..64 printable ASCII characters, no space, not "-".
function checkToken(s, what) {
  if (typeof s !== 'string' || !/^[!-~]{1,64}$/.test(s) || s === '-') {
    fail(`${what}: ${JSON.stringify(s)} is not a valid token (1-64 printable ASCII characters, no spaces)`)
  }
  return s
}

// AV2 track id -> 64-bit integer id, as the official model does: int(track_id), 0 for "AV".
function trackIntId(id) {
  if (id === AV_ID) return 0n
  if (!/^(0|[1-9][0-9]{0,18})$/.test(id)) {
    fail(`track id ${JSON.stringify(id)} is neither "${AV_ID}" nor a decimal integer without leading zeros`)
  }
  const v = BigInt(id)
  if (v > INT64_MAX) fail(`track id ${id} does not fit a signed 64-bit integer`)
  return v
}

function toInt(v, what) {
  if (typeof v === 'bigint') {
    if (v > BigInt(Number.MAX_SAFE_INTEGER) || v < -BigInt(Number.MAX_SAFE_INTEGER)) fail(`${what}: ${v} out of range`)
    return Number(v)
  }
  if (typeof v !== 'number' || !Number.isSafeInteger(v)) fail(`${what}: ${v} is not an integer`)
  return v
}

function findInputs(dir) {
  let names
  try {
    if (!fs.statSync(dir).isDirectory()) fail(`${dir} is not a directory`)
    names = fs.readdirSync(dir)
  } catch (e) {
    if (e instanceof ImportError) throw e
    fail(`cannot read scenario directory ${dir}: ${e.message}`)
  }
  const pq = names.filter(n => /^scenario_.+\.parquet$/.test(n))
  const mp = names.filter(n => /^log_map_archive_.+\.json$/.test(n))
  if (pq.length !== 1) fail(`${dir}: expected exactly one scenario_<id>.parquet, found ${pq.length}`)
  if (mp.length !== 1) fail(`${dir}: expected exactly one log_map_archive_<id>.json, found ${mp.length}`)
  const id = pq[0].slice('scenario_'.length, -'.parquet'.length)
  const mapId = mp[0].slice('log_map_archive_'.length, -'.json'.length)
  if (id !== mapId) fail(`${dir}: scenario file ${pq[0]} and map file ${mp[0]} name different scenarios`)
  return { id, parquet: path.join(dir, pq[0]), map: path.join(dir, mp[0]) }
}

export async function readRows(file) {
  const buf = fs.readFileSync(file)
  const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength)
  let meta
  try {
    meta = parquetMetadata(ab)
  } catch (e) {
    fail(`${file}: not a readable Parquet file (${e.message})`)
  }
  const types = new Map()
  for (const el of meta.schema.slice(1)) types.set(el.name, el.type)
  for (const [col, accepted] of Object.entries(COLUMNS)) {
    if (!types.has(col)) fail(`${file}: missing column ${col}`)
    if (!accepted.includes(types.get(col))) {
      fail(`${file}: column ${col} has type ${types.get(col)}, expected ${accepted.join(' or ')}`)
    }
  }
  let rows
  try {
    rows = await parquetReadObjects({ file: ab, columns: Object.keys(COLUMNS), compressors })
  } catch (e) {
    fail(`${file}: cannot decode Parquet data (${e.message})`)
  }
  if (rows.length !== Number(meta.num_rows)) fail(`${file}: decoded ${rows.length} rows, metadata says ${meta.num_rows}`)
  if (rows.length === 0) fail(`${file}: no rows`)
  return rows
}

export function buildScenario(rows, file, expectedId) {
  const first = rows[0]
  for (let i = 0; i < rows.length; i++) {
    const r = rows[i]
    for (const col of Object.keys(COLUMNS)) {
      if (r[col] === null || r[col] === undefined) fail(`${file}: row ${i}: ${col} is null`)
    }
    for (const col of SCENARIO_CONSTANTS) {
      if (r[col] !== first[col]) fail(`${file}: row ${i}: ${col} differs from row 0 (${r[col]} vs ${first[col]})`)
    }
  }
  const scenarioId = checkToken(first.scenario_id, 'scenario_id')
  if (scenarioId !== expectedId) fail(`${file}: scenario_id ${scenarioId} does not match the file name`)
  const city = checkToken(first.city, 'city')
  const numTimesteps = toInt(first.num_timestamps, 'num_timestamps')
  if (numTimesteps < 2 || numTimesteps > 100000) fail(`${file}: num_timestamps ${numTimesteps} out of range`)
  const mapId = first.map_id
  if (typeof mapId === 'bigint' ? mapId < 0n : !(Number.isSafeInteger(mapId) && mapId >= 0)) {
    fail(`${file}: map_id ${mapId} is not a non-negative integer`)
  }
  const start = first.start_timestamp
  const end = first.end_timestamp
  const startN = Number(start)
  const endN = Number(end)
  if (!Number.isFinite(startN) || !Number.isFinite(endN) || !(endN > startN)) {
    fail(`${file}: bad start/end timestamps ${start}, ${end}`)
  }
  const dt = (endN - startN) / (numTimesteps - 1) * 1e-9
  if (Math.abs(dt - TIMESTEP_S) > 1e-6) {
    fail(`${file}: timestamps give a step of ${dt} s, expected AV2's ${TIMESTEP_S} s`)
  }

  // group rows into tracks, in order of first appearance
  const tracks = new Map()
  let maxObserved = -1
  for (let i = 0; i < rows.length; i++) {
    const r = rows[i]
    const where = `${file}: row ${i} (track ${JSON.stringify(r.track_id)})`
    const tid = checkToken(r.track_id, `${where}: track_id`)
    const type = r.object_type
    if (!OBJECT_TYPES.includes(type)) fail(`${where}: unknown object_type ${JSON.stringify(type)}`)
    const cat = toInt(r.object_category, `${where}: object_category`)
    if (cat < 0 || cat > 3) fail(`${where}: object_category ${cat} is not 0..3`)
    const ts = toInt(r.timestep, `${where}: timestep`)
    if (ts < 0 || ts >= numTimesteps) fail(`${where}: timestep ${ts} outside 0..${numTimesteps - 1}`)
    if (typeof r.observed !== 'boolean') fail(`${where}: observed is not a boolean`)
    if (r.observed && ts > maxObserved) maxObserved = ts
    const st = [ts]
    for (const col of ['position_x', 'position_y', 'heading', 'velocity_x', 'velocity_y']) {
      const v = r[col]
      if (typeof v !== 'number' || !Number.isFinite(v)) fail(`${where}: ${col} is not finite (${v})`)
      st.push(v)
    }
    let t = tracks.get(tid)
    if (!t) {
      t = { id: tid, intId: trackIntId(tid), type, cat, states: [], observed: new Map() }
      tracks.set(tid, t)
    } else if (t.type !== type || t.cat !== cat) {
      fail(`${where}: object_type/category ${type}/${cat} differ from the track's earlier rows (${t.type}/${t.cat})`)
    }
    if (t.observed.has(ts)) fail(`${where}: a second state at timestep ${ts}`)
    t.observed.set(ts, r.observed)
    t.states.push(st)
  }

  // history length: `observed` must be true exactly for timesteps below it
  const numHistory = maxObserved + 1
  if (numHistory < 1 || numHistory >= numTimesteps) {
    fail(`${file}: observed flags give ${numHistory} history steps of ${numTimesteps}`)
  }
  const intIds = new Map()
  for (const t of tracks.values()) {
    for (const [ts, obs] of t.observed) {
      if (obs !== (ts < numHistory)) {
        fail(`${file}: track ${t.id} timestep ${ts}: observed=${obs}, but history is timesteps 0..${numHistory - 1}`)
      }
    }
    const other = intIds.get(t.intId)
    if (other !== undefined) fail(`${file}: track ids ${other} and ${t.id} map to the same integer id ${t.intId}`)
    intIds.set(t.intId, t.id)
    t.states.sort((a, b) => a[0] - b[0])
  }

  const focal = checkToken(first.focal_track_id, 'focal_track_id')
  const ft = tracks.get(focal)
  if (!ft) fail(`${file}: focal track ${focal} has no states`)
  if (ft.cat !== FOCAL_CATEGORY) fail(`${file}: focal track ${focal} has category ${ft.cat}, expected ${FOCAL_CATEGORY}`)
  if (!ft.observed.has(numHistory - 1)) fail(`${file}: focal track ${focal} has no state at the last history step ${numHistory - 1}`)
  for (const t of tracks.values()) {
    if (t.cat === FOCAL_CATEGORY && t.id !== focal) fail(`${file}: track ${t.id} has the focal category but is not the focal track ${focal}`)
  }
  const scored = [...tracks.values()].filter(t => t.cat === SCORED_CATEGORY).map(t => t.id)
  return {
    scenarioId, city, mapId, numTimesteps, numHistory, start, end, focal,
    av: tracks.has(AV_ID) ? AV_ID : '-',
    scored, tracks: [...tracks.values()],
  }
}

function readPoints(v, what) {
  if (!Array.isArray(v)) fail(`${what}: not a list of points`)
  return v.map((p, i) => {
    if (p === null || typeof p !== 'object') fail(`${what}[${i}]: not a point`)
    const xyz = [p.x, p.y, p.z]
    for (const c of xyz) {
      if (typeof c !== 'number' || !Number.isFinite(c)) fail(`${what}[${i}]: x, y, z must be finite numbers`)
    }
    return xyz
  })
}

export function readLanes(file) {
  let map
  try {
    map = JSON.parse(fs.readFileSync(file, 'utf8'))
  } catch (e) {
    fail(`${file}: not valid JSON (${e.message})`)
  }
  if (map === null || typeof map !== 'object' || Array.isArray(map)) fail(`${file}: top level is not an object`)
  const segs = map.lane_segments
  if (segs === null || typeof segs !== 'object' || Array.isArray(segs)) fail(`${file}: lane_segments missing or not an object`)
  const lanes = []
  for (const [key, s] of Object.entries(segs)) {
    const what = `${file}: lane_segments[${JSON.stringify(key)}]`
    if (s === null || typeof s !== 'object') fail(`${what}: not an object`)
    if (!Number.isSafeInteger(s.id) || s.id < 0) fail(`${what}: id ${s.id} is not a non-negative integer`)
    if (String(s.id) !== key) fail(`${what}: id ${s.id} does not match its key`)
    if (!LANE_TYPES.includes(s.lane_type)) fail(`${what}: unknown lane_type ${JSON.stringify(s.lane_type)}`)
    if (typeof s.is_intersection !== 'boolean') fail(`${what}: is_intersection is not a boolean`)
    const left = readPoints(s.left_lane_boundary, `${what}.left_lane_boundary`)
    const right = readPoints(s.right_lane_boundary, `${what}.right_lane_boundary`)
    let centerline
    try {
      centerline = computeMidpointLine(left, right, LANE_POINTS, `lane ${s.id}`)
    } catch (e) {
      if (e instanceof CenterlineError) fail(`${file}: cannot compute the centerline: ${e.message}`)
      throw e
    }
    lanes.push({ id: s.id, type: s.lane_type, inter: s.is_intersection, centerline })
  }
  lanes.sort((a, b) => a.id - b.id)
  return lanes
}

export function render(sc, lanes) {
  const out = []
  const line = s => {
    if (s.length > MAX_LINE) fail(`internal: line longer than ${MAX_LINE} characters: ${s.slice(0, 80)}...`)
    out.push(s)
  }
  line(`sharp-scenario ${FORMAT_VERSION}`)
  line(`scenario_id ${sc.scenarioId}`)
  line(`city ${sc.city}`)
  line(`map_id ${sc.mapId}`)
  line(`num_timesteps ${sc.numTimesteps}`)
  line(`num_history ${sc.numHistory}`)
  line(`timestep_s ${fmtFloat(TIMESTEP_S, 'timestep_s')}`)
  line(`start_timestamp_ns ${typeof sc.start === 'bigint' ? sc.start : fmtFloat(sc.start, 'start_timestamp')}`)
  line(`end_timestamp_ns ${typeof sc.end === 'bigint' ? sc.end : fmtFloat(sc.end, 'end_timestamp')}`)
  line(`focal_track ${sc.focal}`)
  line(`av_track ${sc.av}`)
  line(`scored_tracks ${sc.scored.length}`)
  for (const id of sc.scored) line(id)
  line(`tracks ${sc.tracks.length}`)
  for (const t of sc.tracks) {
    line(`track ${t.id} ${t.type} ${t.cat} ${t.states.length}`)
    for (const [ts, ...v] of t.states) {
      line(`${ts} ${v.map((x, k) => fmtFloat(x, `track ${t.id} timestep ${ts} value ${k}`)).join(' ')}`)
    }
  }
  line(`lanes ${lanes.length}`)
  for (const l of lanes) {
    line(`lane ${l.id} ${l.type} ${l.inter ? 1 : 0} ${l.centerline.length}`)
    for (const p of l.centerline) line(p.map(x => fmtFloat(x, `lane ${l.id} centerline`)).join(' '))
  }
  line('end')
  return out.join('\n') + '\n'
}

// Imports one scenario directory into outPath (written to a temporary file and renamed).
async function importOne(dir, outPath) {
  const inp = findInputs(dir)
  const rows = await readRows(inp.parquet)
  const sc = buildScenario(rows, inp.parquet, inp.id)
  const lanes = readLanes(inp.map)
  const text = render(sc, lanes)
  const tmp = `${outPath}.tmp-${process.pid}`
  try {
    fs.writeFileSync(tmp, text)
    fs.renameSync(tmp, outPath)
  } catch (e) {
    try { fs.unlinkSync(tmp) } catch { /* not there */ }
    fail(`cannot write ${outPath}: ${e.message}`)
  }
  const states = sc.tracks.reduce((a, t) => a + t.states.length, 0)
  return { id: sc.scenarioId, tracks: sc.tracks.length, states, lanes: lanes.length }
}

// --all SPLIT_DIR OUT_DIR: every subdirectory of SPLIT_DIR (sorted by name) that
// holds a scenario_*.parquet becomes OUT_DIR/<scenario id>.scenario (SPLIT_DIR
// itself when it is a scenario directory). A refused scenario is reported and
// skipped; the others are still written. Exit 1 if any was refused.
async function importAll(splitDir, outDir) {
  const t0 = process.hrtime.bigint()
  let subdirs
  try {
    if (!fs.statSync(splitDir).isDirectory()) fail(`${splitDir} is not a directory`)
    fs.mkdirSync(outDir, { recursive: true })
    const isScenarioDir = d => fs.readdirSync(d).some(n => /^scenario_.+\.parquet$/.test(n))
    subdirs = isScenarioDir(splitDir)
      ? [splitDir]
      : fs.readdirSync(splitDir, { withFileTypes: true })
        .filter(e => e.isDirectory()).map(e => e.name).sort()
        .map(n => path.join(splitDir, n)).filter(isScenarioDir)
  } catch (e) {
    process.stderr.write(`av2-import: error: ${e instanceof ImportError ? e.message : `cannot read ${splitDir}: ${e.message}`}\n`)
    return 1
  }
  const seen = new Map()
  let written = 0
  let refused = 0
  let last = process.hrtime.bigint()
  for (let i = 0; i < subdirs.length; i++) {
    const dir = subdirs[i]
    try {
      const id = findInputs(dir).id
      if (seen.has(id)) fail(`${dir}: scenario ${id} already imported from ${seen.get(id)}`)
      seen.set(id, dir)
      await importOne(dir, path.join(outDir, `${id}.scenario`))
      written++
    } catch (e) {
      if (!(e instanceof ImportError)) throw e
      refused++
      process.stderr.write(`av2-import: error: ${e.message}\n`)
    }
    const now = process.hrtime.bigint()
    if (now - last > 5_000_000_000n && i + 1 < subdirs.length) {
      last = now
      const s = Number(now - t0) / 1e9
      process.stderr.write(`av2-import: ${i + 1}/${subdirs.length} scenarios, ${((i + 1) / s).toFixed(1)}/s, ` +
        `${((subdirs.length - i - 1) * s / (i + 1)).toFixed(0)} s left\n`)
    }
  }
  const ms = Number(process.hrtime.bigint() - t0) / 1e6
  process.stderr.write(`av2-import: wrote ${written} scenarios to ${outDir}, refused ${refused} ` +
    `(${subdirs.length} scenario directories in ${splitDir}, ${ms.toFixed(1)} ms)\n`)
  return refused ? 1 : 0
}

const USAGE = 'usage: av2-import SCENARIO_DIR OUT.scenario\n' +
  '       av2-import --all SPLIT_DIR OUT_DIR\n'

async function main(argv) {
  if (argv.length === 1 && (argv[0] === '-h' || argv[0] === '--help')) {
    process.stdout.write(USAGE +
      'SCENARIO_DIR holds scenario_<id>.parquet and log_map_archive_<id>.json (Argoverse 2).\n' +
      'Writes the sharp-scenario text format (docs/scenario_format.md).\n' +
      '--all: every scenario directory in SPLIT_DIR (e.g. an AV2 val/ split) -> OUT_DIR/<id>.scenario.\n')
    return 0
  }
  if (argv[0] === '--all') {
    if (argv.length !== 3) {
      process.stderr.write(USAGE)
      return 2
    }
    return importAll(argv[1], argv[2])
  }
  if (argv.length !== 2) {
    process.stderr.write(USAGE)
    return 2
  }
  const [dir, outPath] = argv
  const t0 = process.hrtime.bigint()
  try {
    const r = await importOne(dir, outPath)
    const ms = Number(process.hrtime.bigint() - t0) / 1e6
    process.stderr.write(`av2-import: wrote ${outPath}: ${r.tracks} tracks, ${r.states} states, ` +
      `${r.lanes} lanes (${ms.toFixed(1)} ms)\n`)
    return 0
  } catch (e) {
    if (e instanceof ImportError) {
      process.stderr.write(`av2-import: error: ${e.message}\n`)
      return 1
    }
    throw e
  }
}

// Run as a program (not when imported, e.g. by tests that feed edited rows to buildScenario).
if (process.argv[1] && import.meta.url === pathToFileURL(fs.realpathSync(process.argv[1])).href) {
  process.exitCode = await main(process.argv.slice(2))
}
