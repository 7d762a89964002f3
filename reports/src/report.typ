// The exposure-assessment report. Data come from /report.json (the JSON report,
// every figure already formatted), charts from /charts/<stream>-<chart>.svg.
#let r = json("/report.json")

#let navy = rgb("#1a3a5c")
#let status-colour(s) = if s == "above_limit_value" { rgb("#c62828") } else if s == "above_action_value" { rgb("#f9a825") } else { rgb("#2e7d32") }
#let fig(f) = if f == none { "-" } else if f.unit == "" { f.text } else { f.text + " " + f.unit }
#let light(s) = box(baseline: 20%, circle(radius: 4.5pt, fill: status-colour(s), stroke: none))
#let status-label(s) = if s == "above_limit_value" { "Above limit value" } else if s == "above_action_value" { "Above action value" } else { "Below action value" }

#set document(title: r.title, author: "Vibrolab")
#set page(
  paper: "a4",
  margin: (x: 17mm, top: 20mm, bottom: 22mm),
  header: context {
    if counter(page).get().first() > 1 {
      set text(8pt, fill: luma(90))
      [Vibrolab · #r.title #h(1fr) Subject #r.subject.code]
      v(-6pt)
      line(length: 100%, stroke: 0.4pt + luma(180))
    }
  },
  footer: context {
    set text(7pt, fill: luma(90))
    line(length: 100%, stroke: 0.4pt + luma(180))
    v(-4pt)
    [Vibrolab #r.software_version · generated #r.generated_at #h(1fr) Page #counter(page).display() of #counter(page).final().first() \
     Input SHA-256 #r.input_hash]
  },
)
#set text(font: "Libertinus Serif", size: 10pt, lang: "en")
#set par(justify: false, leading: 0.55em)
#set table(stroke: 0.4pt + luma(175), inset: (x: 5pt, y: 3.5pt))
#let head(..cells) = table.header(..cells.pos().map(c => strong(c)))
#let grid-table = table.with(fill: (x, y) => if y == 0 { rgb("#e6edf5") })
#show heading.where(level: 1): it => block(above: 14pt, below: 8pt)[
  #set text(13pt, fill: navy, weight: "bold")
  #it.body
  #v(-7pt)
  #line(length: 100%, stroke: 0.8pt + navy)
]
#show heading.where(level: 2): set text(11pt, fill: navy)

// Title block.
#block(width: 100%, fill: navy, inset: (x: 12pt, y: 10pt), radius: 2pt)[
  #set text(fill: white)
  #text(18pt, weight: "bold")[#r.title] \
  #text(9.5pt)[Vibration exposure assessment to Directive 2002/44/EC · ISO 5349-1 (hand-arm) · ISO 2631-1 (whole-body) · #r.exposure_kind]
]

#let info = (
  ([Subject code], [#r.subject.code]),
  ([Study], [#r.subject.study]),
)
#let info = if r.session != none {
  info + (
    ([Session], [#r.session.id]),
    ([Activity / condition], [#r.session.activity / #r.session.condition]),
    ([Posture], [#r.session.posture]),
    ([Location], [#r.session.location]),
    ([Measured], [#if r.session.started_at == none [not recorded] else [#r.session.started_at]]),
    ([Equipment], [#if r.session.equipment.len() == 0 [none registered] else [#r.session.equipment.join(linebreak())]]),
  )
} else { info }
#table(
  columns: (34%, 1fr),
  stroke: none,
  inset: (x: 0pt, y: 2.5pt),
  ..info.map(((k, v)) => (text(fill: luma(70))[#k], v)).flatten(),
)

// Headline result with its traffic light.
#let s = r.summary
#block(width: 100%, stroke: 1.4pt + status-colour(s.status), inset: 10pt, radius: 3pt, above: 10pt)[
  #grid(
    columns: (40pt, 1fr),
    gutter: 12pt,
    align: horizon,
    circle(radius: 17pt, fill: status-colour(s.status), stroke: none),
    [
      #text(15pt, weight: "bold")[A(8) = #s.a8.text #s.a8.unit] #h(10pt) #text(12pt)[#s.points.text exposure points] \
      #text(11.5pt, weight: "bold", fill: status-colour(s.status).darken(25%))[#s.status_label] \
      #if s.at("a8_uncertainty", default: none) != none [#text(9pt)[#s.a8_uncertainty] \ ]
      #text(9pt)[#s.basis]
    ],
  )
]

#grid-table(
  columns: (1fr, auto, auto, auto),
  align: (left, right, right, right),
  head([Quantity], [Result], [Action value], [Limit value]),
  [Daily exposure A(8)], [#fig(s.a8)], [#fig(r.limits.action_value)], [#fig(r.limits.limit_value)],
  [Exposure points], [#s.points.text], [100], [#r.limits.limit_points.text],
  [Daily exposure duration], [#fig(s.exposure_h)], [], [],
  ..if s.a_hv != none { ([Vibration total value a#sub[hv]], [#fig(s.a_hv)], [], []) } else { () },
  ..if s.vdv != none { ([Daily VDV], [#fig(s.vdv)], [], []) } else { () },
  [Time to reach], [], [#fig(s.time_to_action_value)], [#fig(s.time_to_limit_value)],
)
#text(8pt, fill: luma(80))[#r.limits.source]

#if r.tasks.len() > 0 [
  = Tasks of the day
  #grid-table(
    columns: (1fr, auto, auto, auto, auto, auto),
    align: (left, left, right, right, right, right),
    head([Task], [Source], [Magnitude (m/s²)], [Duration (h)], [A#sub[i]\(8) (m/s²)], [Points]),
    ..r.tasks.map(t => (t.name, t.source, t.a.text, t.duration_h.text, t.a8.text, t.points.text)).flatten(),
  )
]

#if r.warnings.len() > 0 [
  = Warnings
  #list(..r.warnings.map(w => [*#w.code* — #w.message]))
]

#for (i, st) in r.streams.enumerate() [
  #pagebreak(weak: true)
  = Stream #st.id: #st.placement

  #grid(
    columns: (1fr, 1fr),
    gutter: 12pt,
    [
      == Sensor
      #if st.sensor == none [No sensor registered for this stream; no calibration on record.] else [
        #table(
          columns: (auto, 1fr),
          column-gutter: 0.8em,
          stroke: none,
          inset: (x: 0pt, y: 2pt),
          text(fill: luma(70))[Model], [#st.sensor.model],
          text(fill: luma(70))[Serial], [#st.sensor.serial],
          text(fill: luma(70))[Range], [± #fig(st.sensor.range)],
          text(fill: luma(70))[Calibration], [#box(baseline: 20%, circle(radius: 4pt, fill: if st.sensor.calibrated { rgb("#2e7d32") } else { rgb("#f9a825") }, stroke: none)) #st.sensor.calibration],
        )
      ]
    ],
    [
      == Method
      #table(
        columns: (auto, 1fr),
        column-gutter: 0.8em,
        stroke: none,
        inset: (x: 0pt, y: 2pt),
        text(fill: luma(70))[Weighting (x, y, z)], [#st.method.weighting],
        text(fill: luma(70))[Filter], [#st.method.weighting_filter],
        text(fill: luma(70))[Running r.m.s.], [#st.method.running_rms],
        text(fill: luma(70))[Sample rate], [#fig(st.method.sample_rate)],
        text(fill: luma(70))[Duration], [#fig(st.method.duration) (#st.method.samples.text samples)],
        text(fill: luma(70))[Software], [Vibrolab #st.method.software_version],
      )
    ],
  )

  == Per-axis results
  #grid-table(
    columns: (auto, auto, auto, 1fr, 1fr, 1fr, 1fr, 1fr, 1fr),
    align: (left, left) + (right,) * 7,
    head([Axis], [Weighting], [k], [Unweighted r.m.s. (m/s²)], [a#sub[w] (m/s²)], [Weighted peak (m/s²)], [Crest factor], [VDV (m/s#super[1.75])], [MTVV (m/s²)]),
    ..st.axes.map(a => (a.axis, a.weighting, a.k.text, a.rms.text, a.weighted_rms.text, a.weighted_peak.text, a.crest_factor.text, a.vdv.text, a.mtvv.text)).flatten(),
  )

  #let d = st.daily
  #grid-table(
    columns: (1fr, auto, auto, auto, auto, auto),
    align: (left, right, right, right, right, left),
    head([This record as a day], [a#sub[hv] (m/s²)], [A(8) (m/s²)], [Points], [Time to EAV / ELV], [Status]),
    [#fig(d.exposure_h) of exposure], [#if st.a_hv == none [-] else [#st.a_hv.text]], [#d.a8.text], [#d.points.text],
    [#d.time_to_action_value.text / #d.time_to_limit_value.text #if d.time_to_action_value.unit != "" [#d.time_to_action_value.unit]],
    [#light(d.status) #status-label(d.status)],
  )
  #if d.vdv != none [Daily VDV: #fig(d.vdv)]
  #if d.at("a8_uncertainty", default: none) != none [#d.a8_uncertainty]

  #if st.at("guidance", default: none) != none [
    #let g = st.guidance
    == ISO 2631-1 health guidance and comfort
    _#g.applicability._

    #grid-table(
      columns: (auto, 1fr),
      align: (left, left),
      head([ISO 2631-1], [This record as a day]),
      [Health guidance caution zone (Annex B), r.m.s.], [#g.health_rms],
      [Health guidance caution zone (Annex B), VDV], [#g.health_vdv],
      [Comfort (Annex C), total value a#sub[v]], [#g.comfort],
    )
    #image("/charts/" + str(i) + "-zone.svg", width: 100%)
  ]

  #if st.at("motion_sickness", default: none) != none [
    == Motion sickness (ISO 2631-1 clause 9)
    #st.motion_sickness
  ]

  #if st.at("shocks", default: none) != none [
    == Shock events
    #st.shocks.summary

    #if st.shocks.events.len() > 0 [
      #grid-table(
        columns: (auto, auto, auto, auto, auto),
        align: (right, right, right, right, right),
        head([Start], [Duration], [Weighted peak], [VDV contribution], [Share of VDV#super[4]]),
        ..st.shocks.events.map(e => ([#fig(e.start)], [#fig(e.duration)], [#fig(e.peak)], [#fig(e.vdv)], [#fig(e.share)])).flatten(),
      )
      #image("/charts/" + str(i) + "-shocks.svg", width: 100%)
    ]
  ]

  #if st.warnings.len() > 0 [
    == Warnings for this stream
    #list(..st.warnings.map(w => [*#w.code* — #w.message]))
  ]

  == Charts
  #image("/charts/" + str(i) + "-time.svg", width: 100%)
  #image("/charts/" + str(i) + "-running.svg", width: 100%)
  #image("/charts/" + str(i) + "-spectrum.svg", width: 100%)
  #image("/charts/" + str(i) + "-bands.svg", width: 100%)
]

#for (j, a) in r.at("agreements", default: ()).enumerate() [
  = Sensor agreement: #a.test against #a.reference
  #a.summary

  #grid-table(
    columns: (auto, 1fr, 1fr, 1fr, 1.6fr, 1fr, 1fr),
    align: (left,) + (right,) * 6,
    head([Axis], [Lag], [a#sub[w] ratio], [Bias (m/s²)], [Limits of agreement (m/s²)], [Gain], [Offset (m/s²)]),
    ..a.rows.map(x => (x.axis, fig(x.lag), x.a_w_ratio.text, x.bias.text, x.limits.text, x.gain.text, x.offset.text)).flatten(),
  )
  #image("/charts/agreement-" + str(j) + "-bland-altman.svg", width: 100%)
  #image("/charts/agreement-" + str(j) + "-bands.svg", width: 100%)
]

= Model and measurement
#if r.model.available [
  #r.model.note.

  #grid-table(
    columns: (1fr, auto, auto),
    align: (left, right, right),
    head([Quantity], [Model], [Measured]),
    ..r.model.rows.map(m => (m.quantity, fig(m.model), fig(m.measured))).flatten(),
  )
] else [#r.model.note.]

= Method notes
#set text(9pt)
Frequency weighting W#sub[h] (ISO 5349-1:2001) for hand-arm, W#sub[d]/W#sub[k] with k = 1.4, 1.4, 1.0 (ISO 2631-1:1997, seated, health) for whole-body.
a#sub[hv] = √(a#sub[hwx]² + a#sub[hwy]² + a#sub[hwz]²); A(8) = a · √(T / 8 h); exposure points = (A(8) / action value)² · 100 (HSE).
Per-axis values are given without k factors; the daily figures apply them.
Every figure is computed from the stored samples with the stored parameters; the input hash above identifies the data and the request.
