//! Evaluates a trained sacsim policy from a checkpoint's `model.safetensors` with nothing but the
//! `safetensors` crate: what a robot's controller in Rust (or, line for line, in C) does.
//!
//! ```text
//! safetensors-policy runs/x/checkpoints/step-000020000/model.safetensors --low -2 --high 2 < obs.txt
//! ```
//!
//! Reads one observation per line from stdin (numbers separated by spaces or commas) and prints
//! one action per line. The actor is `actor.fc1` ... `actor.fcN` (PyTorch's `Linear`: `weight`
//! is `[out, in]` row-major float32, `bias` `[out]`), ReLU between layers. The last layer gives
//! `2 * act_dim` values: the first `act_dim` are the mean (the rest, the log-std, only matter for
//! sampling). The deterministic action is `low + (tanh(mean) + 1) / 2 * (high - low)` with the
//! env's bounds, which a checkpoint's `state.json` keeps as `action_low` and `action_high`.

use std::io::{BufRead, Write};

use safetensors::{Dtype, SafeTensors};

/// One `Linear` layer: `weight` `[outputs, inputs]` row-major, `bias` `[outputs]`.
struct Layer {
    weight: Vec<f32>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

/// A tensor's shape and float32 values.
type Floats = (Vec<usize>, Vec<f32>);

/// The actor's layers from the model file, `actor.fc1` first.
fn read_actor(bytes: &[u8]) -> Result<Vec<Layer>, String> {
    let st = SafeTensors::deserialize(bytes).map_err(|e| format!("not a safetensors file: {e}"))?;
    let floats = |name: &str| -> Result<Option<Floats>, String> {
        let Ok(t) = st.tensor(name) else {
            return Ok(None);
        };
        if t.dtype() != Dtype::F32 {
            return Err(format!("{name}: expected float32, found {:?}", t.dtype()));
        }
        let values = t
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok(Some((t.shape().to_vec(), values)))
    };
    let mut layers = Vec::new();
    for i in 1.. {
        let Some((shape, weight)) = floats(&format!("actor.fc{i}.weight"))? else {
            break;
        };
        let (_, bias) = floats(&format!("actor.fc{i}.bias"))?
            .ok_or_else(|| format!("actor.fc{i}.bias is missing"))?;
        let [outputs, inputs] = shape[..] else {
            return Err(format!(
                "actor.fc{i}.weight: expected 2 dimensions, found {shape:?}"
            ));
        };
        if bias.len() != outputs || layers.last().is_some_and(|l: &Layer| l.outputs != inputs) {
            return Err(format!("actor.fc{i}: shapes do not chain"));
        }
        layers.push(Layer {
            weight,
            bias,
            inputs,
            outputs,
        });
    }
    if layers.is_empty() {
        return Err("no actor.fc1.weight: not a sacsim checkpoint's model.safetensors".into());
    }
    Ok(layers)
}

/// The deterministic action of one observation.
fn act(layers: &[Layer], obs: &[f64], low: &[f64], high: &[f64]) -> Vec<f64> {
    // The network runs in float32, as it was trained; each sum is taken in f64 and rounded once.
    let mut x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
    let act_dim = layers[layers.len() - 1].outputs / 2;
    for (i, l) in layers.iter().enumerate() {
        let last = i + 1 == layers.len();
        let rows = if last { act_dim } else { l.outputs };
        x = (0..rows)
            .map(|j| {
                let w = &l.weight[j * l.inputs..(j + 1) * l.inputs];
                let sum: f64 = w.iter().zip(&x).map(|(a, b)| *a as f64 * *b as f64).sum();
                let y = (sum + l.bias[j] as f64) as f32;
                if last { y } else { y.max(0.0) }
            })
            .collect();
    }
    x.iter()
        .enumerate()
        .map(|(j, m)| low[j] + (m.tanh() as f64 + 1.0) * 0.5 * (high[j] - low[j]))
        .collect()
}

fn numbers(text: &str, what: &str) -> Result<Vec<f64>, String> {
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse()
                .map_err(|_| format!("{what}: {s:?} is not a number"))
        })
        .collect()
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: safetensors-policy MODEL.safetensors --low L1,L2,.. --high H1,H2,.. < observations";
    let (mut model, mut low, mut high) = (None, None, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--low" => low = Some(numbers(it.next().ok_or(usage)?, "--low")?),
            "--high" => high = Some(numbers(it.next().ok_or(usage)?, "--high")?),
            _ if model.is_none() => model = Some(a.clone()),
            _ => return Err(usage.into()),
        }
    }
    let (Some(model), Some(low), Some(high)) = (model, low, high) else {
        return Err(usage.into());
    };
    let bytes = std::fs::read(&model).map_err(|e| format!("{model}: {e}"))?;
    let layers = read_actor(&bytes).map_err(|e| format!("{model}: {e}"))?;
    let (obs_dim, act_dim) = (layers[0].inputs, layers[layers.len() - 1].outputs / 2);
    if low.len() != act_dim || high.len() != act_dim {
        return Err(format!("--low and --high: expected {act_dim} values each"));
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| format!("stdin: {e}"))?;
        let obs = numbers(&line, &format!("line {}", n + 1))?;
        if obs.is_empty() {
            continue;
        }
        if obs.len() != obs_dim {
            return Err(format!(
                "line {}: {} values, expected {obs_dim}",
                n + 1,
                obs.len()
            ));
        }
        let a = act(&layers, &obs, &low, &high);
        let text: Vec<String> = a.iter().map(|v| v.to_string()).collect();
        writeln!(out, "{}", text.join(" ")).map_err(|e| format!("stdout: {e}"))?;
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
