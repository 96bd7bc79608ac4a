//! Batches of captures: the list of jobs one `capture --each` run makes (models × clips), each
//! job's output path from an `--out` template, the share of the jobs one shard of a batch takes,
//! and the manifest that records what became of them.
//!
//! Owns the template syntax, the sanitising of template fields (a model or clip name never
//! places a file outside the folder the template names), the refusal of two jobs with one
//! output, the shard rule and the manifest's shape. Pure data: loads no model, touches no GPU,
//! writes no file and prints nothing; the caller lists the models' clips and runs the jobs.

use serde::Serialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Component, Path, PathBuf};

/// The fields an `--out` template may name, as written in it.
pub const FIELDS: &str = "{model}, {clip}, {clip_index}, {index}";

/// What `{clip}` and `{clip_index}` become for a model without clips (drawn in its rest pose).
pub const NO_CLIP: &str = "rest";

/// The longest a field's text may be, in bytes, once sanitised: file systems refuse names
/// longer than 255 bytes, and a template may put more than one field in one name.
const FIELD_LIMIT: usize = 96;

/// Why a template, a shard or a job list is refused; each message is one line.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum BatchError {
    /// The template names a field that does not exist, or its braces do not pair.
    #[error("--out '{template}': {problem}")]
    Template { template: String, problem: String },
    /// `--shard` is not `I/N` with `0 ≤ I < N`.
    #[error("--shard '{0}': give I/N with 0 <= I < N, e.g. 0/4")]
    Shard(String),
    /// Two jobs would write the same output.
    #[error(
        "--out '{template}': jobs {first} ({first_job}) and {second} ({second_job}) both write {}; \
         add {{model}}, {{clip}} or {{index}} to the template",
        path.display()
    )]
    SameOutput {
        template: String,
        first: usize,
        first_job: String,
        second: usize,
        second_job: String,
        path: PathBuf,
    },
}

/// One field of a template.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Field {
    /// The model file's stem.
    Model,
    /// The clip's name, or its index where it has none.
    Clip,
    /// The clip's index in the model.
    ClipIndex,
    /// The job's number in the batch.
    Index,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Part {
    Text(String),
    Field(Field),
}

/// An `--out` template: text with fields in braces (`renders/{model}/{clip}`), `{{` and `}}`
/// for literal braces. See [`FIELDS`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Template {
    text: String,
    parts: Vec<Part>,
}

impl Template {
    /// Parses `text`, refusing unknown fields and unpaired braces.
    pub fn parse(text: &str) -> Result<Self, BatchError> {
        let bad = |problem: String| BatchError::Template {
            template: text.to_string(),
            problem,
        };
        let mut parts = Vec::new();
        let mut literal = String::new();
        let mut chars = text.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '{' if chars.peek() == Some(&'{') => {
                    chars.next();
                    literal.push('{');
                }
                '}' if chars.peek() == Some(&'}') => {
                    chars.next();
                    literal.push('}');
                }
                '{' => {
                    let mut name = String::new();
                    loop {
                        match chars.next() {
                            Some('}') => break,
                            Some(c) => name.push(c),
                            None => return Err(bad(format!("'{{{name}' is not closed by '}}'"))),
                        }
                    }
                    let field = match name.as_str() {
                        "model" => Field::Model,
                        "clip" => Field::Clip,
                        "clip_index" => Field::ClipIndex,
                        "index" => Field::Index,
                        _ => {
                            return Err(bad(format!(
                                "no field {{{name}}} (fields: {FIELDS}; {{{{ and }}}} for braces)"
                            )))
                        }
                    };
                    if !literal.is_empty() {
                        parts.push(Part::Text(std::mem::take(&mut literal)));
                    }
                    parts.push(Part::Field(field));
                }
                '}' => return Err(bad("'}' without '{' (write }} for a brace)".into())),
                c => literal.push(c),
            }
        }
        if !literal.is_empty() {
            parts.push(Part::Text(literal));
        }
        Ok(Self {
            text: text.to_string(),
            parts,
        })
    }

    /// The template as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether the template names any field (without one, every job of a batch would write the
    /// same output).
    pub fn has_fields(&self) -> bool {
        self.parts.iter().any(|p| matches!(p, Part::Field(_)))
    }

    /// The path for job `index` of `spec`, every field [`sanitise`]d.
    fn expand(&self, index: usize, spec: &JobSpec) -> PathBuf {
        let mut out = String::new();
        for part in &self.parts {
            match part {
                Part::Text(t) => out.push_str(t),
                Part::Field(field) => out.push_str(&sanitise(&match field {
                    Field::Model => model_stem(&spec.model),
                    Field::Clip => spec.clip.as_ref().map_or(NO_CLIP.into(), |c| {
                        c.name.clone().unwrap_or_else(|| c.index.to_string())
                    }),
                    Field::ClipIndex => spec
                        .clip
                        .as_ref()
                        .map_or(NO_CLIP.into(), |c| c.index.to_string()),
                    Field::Index => index.to_string(),
                })),
            }
        }
        PathBuf::from(out)
    }
}

/// A model file's stem: `renders/Fox.glb` is `Fox`.
fn model_stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
}

/// `text` made safe as part of one file name on Linux, macOS and Windows: path separators
/// (`/`, `\`), a drive letter's `:`, the other characters Windows refuses (`*?"<>|`) and
/// control characters (NUL among them) become `_`; so do trailing dots and spaces (Windows drops
/// them) and a name of dots alone (`.`, `..`); an empty name is `_`; long names are cut to
/// 96 bytes. A field's text therefore holds no separator and, being never all dots, never makes
/// a `.` or `..` component, so it cannot climb out of the folder its template names.
pub fn sanitise(text: &str) -> String {
    let mut out: String = text
        .chars()
        .map(|c| match c {
            '/' | '\\' | ':' | '*' | '?' | '"' | '<' | '>' | '|' => '_',
            c if c.is_control() => '_',
            c => c,
        })
        .collect();
    if out.len() > FIELD_LIMIT {
        let mut end = FIELD_LIMIT;
        while !out.is_char_boundary(end) {
            end -= 1;
        }
        out.truncate(end);
    }
    let kept = out.trim_end_matches(['.', ' ']).len();
    let trailing = out.len() - kept;
    out.truncate(kept);
    out.extend(std::iter::repeat_n('_', trailing));
    if out.is_empty() {
        out.push('_');
    }
    out
}

/// A clip of a model, as a job names it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClipRef {
    /// Its index in the model's clips.
    pub index: usize,
    /// Its name in the file, if any.
    pub name: Option<String>,
}

/// What the caller found out about one job before any is run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobSpec {
    /// The model file, as typed.
    pub model: PathBuf,
    /// The clip it plays; `None` for a model without clips, or one that failed to load.
    pub clip: Option<ClipRef>,
    /// Frames the job draws.
    pub frames: usize,
    /// Why the job cannot run (its model failed to load, or lacks the clip asked for): one line
    /// naming the file.
    pub error: Option<String>,
}

impl JobSpec {
    /// The job in words: `Fox.glb Survey`, `Fox.glb #2` for an unnamed clip, `Fox.glb` without.
    pub fn describe(&self) -> String {
        let model = self.model.display();
        match &self.clip {
            Some(ClipRef { name: Some(n), .. }) => format!("{model} {n}"),
            Some(ClipRef { index, name: None }) => format!("{model} #{index}"),
            None => model.to_string(),
        }
    }
}

/// One job of a batch.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Job {
    /// Its number in the whole batch (the same on every shard), `{index}` in templates.
    pub index: usize,
    pub spec: JobSpec,
    /// Where its frames go: the template expanded. `None` when the job cannot run.
    pub output: Option<PathBuf>,
}

/// Every job of a batch, in the order of its models and, within one, of its clips.
#[derive(Clone, Debug)]
pub struct Batch {
    pub jobs: Vec<Job>,
}

impl Batch {
    /// Numbers the jobs and expands `template` for each that can run; refuses, up front, two
    /// jobs that would write the same output (compared after removing `.` components, so
    /// `a/./b` and `a/b` are one path).
    pub fn new(specs: Vec<JobSpec>, template: &Template) -> Result<Self, BatchError> {
        let jobs: Vec<Job> = specs
            .into_iter()
            .enumerate()
            .map(|(index, spec)| Job {
                output: spec.error.is_none().then(|| template.expand(index, &spec)),
                index,
                spec,
            })
            .collect();
        let mut seen: HashMap<PathBuf, usize> = HashMap::new();
        for job in &jobs {
            let Some(output) = &job.output else { continue };
            let key: PathBuf = output
                .components()
                .filter(|c| *c != Component::CurDir)
                .collect();
            if let Some(&first) = seen.get(&key) {
                return Err(BatchError::SameOutput {
                    template: template.text().to_string(),
                    first,
                    first_job: jobs[first].spec.describe(),
                    second: job.index,
                    second_job: job.spec.describe(),
                    path: output.clone(),
                });
            }
            seen.insert(key, job.index);
        }
        Ok(Self { jobs })
    }

    /// The jobs `shard` takes, in batch order.
    pub fn shard(&self, shard: Shard) -> impl Iterator<Item = &Job> {
        self.jobs.iter().filter(move |j| shard.takes(j.index))
    }
}

/// One of `count` equal shares of a batch: `--shard I/N`.
///
/// Job `k` belongs to shard `k mod N`. The job list is a function of the command line and the
/// files alone (models in the order given, clips in each file's order), so every machine that
/// runs the same command over the same files agrees on it; taking jobs round-robin by their
/// number gives shards whose sizes differ by at most one, and a job's shard can be read off its
/// `{index}`. (A hash of each output path would also be stable, but leaves small batches
/// unevenly split: with N = number of jobs, some shards would get none and others two.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0 to `count - 1`.
    pub index: usize,
    /// How many shards the batch is split into, at least 1.
    pub count: usize,
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Self, BatchError> {
        let bad = || BatchError::Shard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether job number `job` belongs to this shard.
    pub fn takes(self, job: usize) -> bool {
        job % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What became of one job.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every output written.
    Written,
    /// Not run: `--skip-existing` found all its outputs there.
    Skipped,
    /// It failed, or never ran: one line saying why.
    Failed(String),
}

/// One line of a manifest: `{"model": PATH, "clip": NAME, "clip_index": I, "outputs": [PATH,
/// …], "ok": BOOL}`, with `"skipped": true` for a job whose outputs were already there and
/// `"error"` for one that failed.
#[derive(Clone, Debug, Serialize)]
pub struct ManifestLine {
    /// The model file, as typed.
    pub model: String,
    /// The clip's name; `null` for an unnamed clip (see `clip_index`) or no clip.
    pub clip: Option<String>,
    /// The clip's index in the model; `null` for no clip.
    pub clip_index: Option<usize>,
    /// Every file the job writes (for a PNG sequence, each frame), whether or not it got to.
    pub outputs: Vec<String>,
    /// Whether all its outputs are there, written now or skipped.
    pub ok: bool,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub skipped: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl ManifestLine {
    /// The line for `job`, which writes `outputs`, after `outcome`.
    pub fn new(job: &Job, outputs: &[PathBuf], outcome: &Outcome) -> Self {
        Self {
            model: job.spec.model.display().to_string(),
            clip: job.spec.clip.as_ref().and_then(|c| c.name.clone()),
            clip_index: job.spec.clip.as_ref().map(|c| c.index),
            outputs: outputs.iter().map(|p| p.display().to_string()).collect(),
            ok: !matches!(outcome, Outcome::Failed(_)),
            skipped: *outcome == Outcome::Skipped,
            error: match outcome {
                Outcome::Failed(e) => Some(e.clone()),
                _ => None,
            },
        }
    }
}

/// The manifest's text: one JSON object a line, in the order given.
pub fn manifest(lines: &[ManifestLine]) -> String {
    lines
        .iter()
        .map(|l| serde_json::to_string(l).expect("a manifest line serialises") + "\n")
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(model: &str, clip: Option<(usize, Option<&str>)>) -> JobSpec {
        JobSpec {
            model: PathBuf::from(model),
            clip: clip.map(|(index, name)| ClipRef {
                index,
                name: name.map(str::to_string),
            }),
            frames: 3,
            error: None,
        }
    }

    fn outputs(batch: &Batch) -> Vec<String> {
        batch
            .jobs
            .iter()
            .map(|j| j.output.as_ref().unwrap().display().to_string())
            .collect()
    }

    #[test]
    fn templates_refuse_unknown_fields_and_unpaired_braces() {
        for (text, problem) in [
            ("out/{modle}", "no field {modle}"),
            ("out/{model", "'{model' is not closed"),
            ("out/model}", "'}' without '{'"),
            ("out/{}", "no field {}"),
        ] {
            let e = Template::parse(text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--out '{text}': ")), "{e}");
            assert!(e.contains(problem), "{text}: {e}");
            assert_eq!(e.lines().count(), 1);
        }
        let t = Template::parse("a{{b}}/{index}").unwrap();
        assert!(t.has_fields());
        assert!(!Template::parse("frames").unwrap().has_fields());
        let b = Batch::new(vec![spec("Fox.glb", None)], &t).unwrap();
        assert_eq!(outputs(&b), ["a{b}/0"]);
    }

    #[test]
    fn every_field_expands() {
        let t = Template::parse("r/{model}/{clip}-{clip_index}-{index}").unwrap();
        let b = Batch::new(
            vec![
                spec("models/Fox.glb", Some((1, Some("Walk")))),
                spec("Man.gltf", Some((2, None))),
                spec("Box.fbx", None),
            ],
            &t,
        )
        .unwrap();
        assert_eq!(
            outputs(&b),
            ["r/Fox/Walk-1-0", "r/Man/2-2-1", "r/Box/rest-rest-2"]
        );
    }

    #[test]
    fn sanitised_fields_stay_inside_the_templates_folder() {
        for name in [
            "../../x",
            "/etc/x",
            "..",
            ".",
            "...",
            "",
            "a\0b",
            "C:\\Windows\\x",
            "c:x",
            "x/..",
            "\\\\server\\share",
            "trailing. ",
            &"é".repeat(200),
        ] {
            let field = sanitise(name);
            assert!(!field.is_empty(), "{name:?}");
            assert!(field.len() <= FIELD_LIMIT, "{name:?}");
            assert!(!field.chars().all(|c| c == '.'), "{name:?} -> {field:?}");
            for bad in ['/', '\\', ':', '\0'] {
                assert!(!field.contains(bad), "{name:?} -> {field:?}");
            }
            assert!(!field.ends_with(['.', ' ']), "{name:?} -> {field:?}");
            let t = Template::parse("renders/{model}/{clip}").unwrap();
            let b = Batch::new(vec![spec("Fox.glb", Some((0, Some(name))))], &t).unwrap();
            let out = b.jobs[0].output.clone().unwrap();
            let under = out.strip_prefix("renders/Fox").unwrap();
            let parts: Vec<Component> = under.components().collect();
            assert_eq!(parts.len(), 1, "{name:?} -> {}", out.display());
            assert!(
                matches!(parts[0], Component::Normal(_)),
                "{name:?} -> {}",
                out.display()
            );
        }
        assert_eq!(sanitise("../../x"), ".._.._x");
        assert_eq!(sanitise(".."), "__");
        assert_eq!(sanitise(""), "_");
        assert_eq!(sanitise("Run 2"), "Run 2");
    }

    #[test]
    fn two_jobs_with_one_output_are_refused() {
        let t = Template::parse("r/{model}").unwrap();
        let e = Batch::new(
            vec![
                spec("a/Fox.glb", Some((0, Some("Walk")))),
                spec("b/Fox.glb", Some((0, Some("Walk")))),
            ],
            &t,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--out 'r/{model}': jobs 0 (a/Fox.glb Walk) and 1 (b/Fox.glb Walk) both write r/Fox; \
             add {model}, {clip} or {index} to the template"
        );
        // Different names that sanitise alike collide too.
        let t = Template::parse("r/./{clip}").unwrap();
        let e = Batch::new(
            vec![
                spec("Fox.glb", Some((0, Some("a/b")))),
                spec("Fox.glb", Some((1, Some("a:b")))),
            ],
            &t,
        )
        .unwrap_err();
        assert!(matches!(e, BatchError::SameOutput { .. }), "{e}");
        // A job that cannot run writes nothing, so it collides with nothing.
        let mut broken = spec("Fox.glb", None);
        broken.error = Some("Fox.glb: empty file".into());
        let b = Batch::new(vec![broken, spec("Fox.glb", None)], &t).unwrap();
        assert_eq!(b.jobs[0].output, None);
    }

    #[test]
    fn shards_parse_and_refuse_what_is_not_i_of_n() {
        assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
        assert_eq!(Shard::parse("0/1"), Ok(Shard::ALL));
        for bad in ["5/5", "1/0", "-1/4", "a/4", "3", "1/2/3", ""] {
            let e = Shard::parse(bad).unwrap_err().to_string();
            assert_eq!(
                e,
                format!("--shard '{bad}': give I/N with 0 <= I < N, e.g. 0/4")
            );
        }
    }

    #[test]
    fn the_shards_of_a_batch_take_every_job_exactly_once() {
        let t = Template::parse("{index}").unwrap();
        for jobs in [0, 1, 5, 17, 64] {
            let specs = (0..jobs)
                .map(|i| spec(&format!("m{i}.glb"), None))
                .collect();
            let batch = Batch::new(specs, &t).unwrap();
            for count in 1..=9 {
                let mut taken = vec![0; jobs];
                let mut sizes = Vec::new();
                for index in 0..count {
                    let mine: Vec<usize> = batch
                        .shard(Shard { index, count })
                        .map(|j| j.index)
                        .collect();
                    assert!(mine.windows(2).all(|w| w[0] < w[1]), "in batch order");
                    sizes.push(mine.len());
                    for j in mine {
                        taken[j] += 1;
                    }
                }
                assert!(
                    taken.iter().all(|&n| n == 1),
                    "{jobs} jobs, {count}: {taken:?}"
                );
                let (lo, hi) = (sizes.iter().min(), sizes.iter().max());
                assert!(hi.unwrap() - lo.unwrap() <= 1, "{sizes:?}");
            }
        }
    }

    #[test]
    fn manifest_lines_say_what_became_of_each_job() {
        let t = Template::parse("r/{clip}").unwrap();
        let b = Batch::new(
            vec![
                spec("Fox.glb", Some((0, Some("Walk")))),
                spec("Fox.glb", Some((1, None))),
            ],
            &t,
        )
        .unwrap();
        let files = [PathBuf::from("r/Walk/frame_0000.png")];
        let text = manifest(&[
            ManifestLine::new(&b.jobs[0], &files, &Outcome::Skipped),
            ManifestLine::new(&b.jobs[1], &[], &Outcome::Failed("Fox.glb: no".into())),
        ]);
        assert_eq!(
            text,
            "{\"model\":\"Fox.glb\",\"clip\":\"Walk\",\"clip_index\":0,\
             \"outputs\":[\"r/Walk/frame_0000.png\"],\"ok\":true,\"skipped\":true}\n\
             {\"model\":\"Fox.glb\",\"clip\":null,\"clip_index\":1,\"outputs\":[],\
             \"ok\":false,\"error\":\"Fox.glb: no\"}\n"
        );
    }
}
