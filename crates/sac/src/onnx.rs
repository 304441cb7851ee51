//! ONNX export of a trained policy: the deterministic actor (its Gemm and Relu layers, the mean
//! half of the last layer, `tanh`, and the scaling to the env's action bounds) as one ONNX graph,
//! written with the messages of ONNX's own schema (`onnx.proto`, the subset a model of this shape
//! uses) through `prost`.
//!
//! The graph has one input `obs` (float32, `[batch, obs_dim]`, `batch` dynamic) and one output
//! `action` (float32, `[batch, act_dim]`); the model's metadata holds the env id, the action
//! bounds, the observation's names where the env declares them, and the sacsim version.

use std::path::Path;

use prost::Message;

use crate::{Policy, SacError};

/// The operator set the graph uses (Gemm, Relu, Tanh, Mul, Add are unchanged since opset 14;
/// opset 17 is supported by every onnxruntime since 1.12).
pub const OPSET: i64 = 17;
/// The ONNX IR version that goes with [`OPSET`].
pub const IR_VERSION: i64 = 8;

/// The messages of `onnx.proto` the export writes, with the schema's field numbers.
mod proto {
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ModelProto {
        #[prost(int64, tag = "1")]
        pub ir_version: i64,
        #[prost(message, repeated, tag = "8")]
        pub opset_import: Vec<OperatorSetIdProto>,
        #[prost(string, tag = "2")]
        pub producer_name: String,
        #[prost(string, tag = "3")]
        pub producer_version: String,
        #[prost(string, tag = "4")]
        pub domain: String,
        #[prost(int64, tag = "5")]
        pub model_version: i64,
        #[prost(string, tag = "6")]
        pub doc_string: String,
        #[prost(message, optional, tag = "7")]
        pub graph: Option<GraphProto>,
        #[prost(message, repeated, tag = "14")]
        pub metadata_props: Vec<StringStringEntryProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct OperatorSetIdProto {
        #[prost(string, tag = "1")]
        pub domain: String,
        #[prost(int64, tag = "2")]
        pub version: i64,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct StringStringEntryProto {
        #[prost(string, tag = "1")]
        pub key: String,
        #[prost(string, tag = "2")]
        pub value: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct GraphProto {
        #[prost(message, repeated, tag = "1")]
        pub node: Vec<NodeProto>,
        #[prost(string, tag = "2")]
        pub name: String,
        #[prost(message, repeated, tag = "5")]
        pub initializer: Vec<TensorProto>,
        #[prost(string, tag = "10")]
        pub doc_string: String,
        #[prost(message, repeated, tag = "11")]
        pub input: Vec<ValueInfoProto>,
        #[prost(message, repeated, tag = "12")]
        pub output: Vec<ValueInfoProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct NodeProto {
        #[prost(string, repeated, tag = "1")]
        pub input: Vec<String>,
        #[prost(string, repeated, tag = "2")]
        pub output: Vec<String>,
        #[prost(string, tag = "3")]
        pub name: String,
        #[prost(string, tag = "4")]
        pub op_type: String,
        #[prost(message, repeated, tag = "5")]
        pub attribute: Vec<AttributeProto>,
    }

    /// `AttributeProto.AttributeType.INT`.
    pub const ATTRIBUTE_INT: i32 = 2;

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct AttributeProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(int64, tag = "3")]
        pub i: i64,
        #[prost(int32, tag = "20")]
        pub r#type: i32,
    }

    /// `TensorProto.DataType.FLOAT`.
    pub const FLOAT: i32 = 1;

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorProto {
        #[prost(int64, repeated, tag = "1")]
        pub dims: Vec<i64>,
        #[prost(int32, tag = "2")]
        pub data_type: i32,
        #[prost(string, tag = "8")]
        pub name: String,
        #[prost(bytes = "vec", tag = "9")]
        pub raw_data: Vec<u8>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ValueInfoProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(message, optional, tag = "2")]
        pub r#type: Option<TypeProto>,
        #[prost(string, tag = "3")]
        pub doc_string: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TypeProto {
        #[prost(message, optional, tag = "1")]
        pub tensor_type: Option<TensorTypeProto>,
    }

    /// `TypeProto.Tensor`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorTypeProto {
        #[prost(int32, tag = "1")]
        pub elem_type: i32,
        #[prost(message, optional, tag = "2")]
        pub shape: Option<TensorShapeProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorShapeProto {
        #[prost(message, repeated, tag = "1")]
        pub dim: Vec<Dimension>,
    }

    /// `TensorShapeProto.Dimension`: a fixed size or a named (dynamic) one.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct Dimension {
        #[prost(oneof = "DimensionValue", tags = "1, 2")]
        pub value: Option<DimensionValue>,
    }

    #[derive(Clone, PartialEq, prost::Oneof)]
    pub enum DimensionValue {
        #[prost(int64, tag = "1")]
        DimValue(i64),
        #[prost(string, tag = "2")]
        DimParam(String),
    }
}

use proto::*;

/// What the model's metadata says besides the weights.
#[derive(Debug, Clone, Default)]
pub struct ExportInfo {
    /// The env id (`None` for a policy trained on a custom factory).
    pub env_id: Option<String>,
    /// The observation's names in order, where the env declares them.
    pub obs_names: Option<Vec<String>>,
}

fn tensor(name: &str, dims: &[usize], values: &[f32]) -> TensorProto {
    TensorProto {
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: FLOAT,
        name: name.to_string(),
        raw_data: crate::tensors::le_bytes(values),
    }
}

fn node(op: &str, name: &str, inputs: &[&str], output: &str) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.to_string()],
        name: name.to_string(),
        op_type: op.to_string(),
        attribute: Vec::new(),
    }
}

fn float_matrix(name: &str, doc: &str, columns: usize) -> ValueInfoProto {
    let dim = |v| Dimension { value: Some(v) };
    ValueInfoProto {
        name: name.to_string(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto {
                    dim: vec![
                        dim(DimensionValue::DimParam("batch".into())),
                        dim(DimensionValue::DimValue(columns as i64)),
                    ],
                }),
            }),
        }),
        doc_string: doc.to_string(),
    }
}

/// A JSON list of the numbers, each printed so that it parses back to the same `f64`.
fn json_list(values: &[f64]) -> String {
    serde_json::to_string(values).expect("finite bounds serialise")
}

impl Policy {
    /// The deterministic policy as a serialised ONNX model (see the module docs).
    pub fn to_onnx(&self, info: &ExportInfo) -> Vec<u8> {
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let tensors = self.tensors();
        let layers = tensors.len() / 2;
        let mut nodes = Vec::new();
        let mut init = Vec::new();
        let mut x = "obs".to_string();
        for l in 0..layers {
            let (wname, wshape, w) = &tensors[2 * l];
            let (bname, _, b) = &tensors[2 * l + 1];
            let last = l + 1 == layers;
            let (wname, bname, rows) = if last {
                // The actor's last layer gives the mean and the log-std of each action: the
                // deterministic policy needs the mean's rows only.
                (format!("{wname}.mean"), format!("{bname}.mean"), ad)
            } else {
                (wname.clone(), bname.clone(), wshape[0])
            };
            let inputs = wshape[1];
            init.push(tensor(&wname, &[rows, inputs], &w[..rows * inputs]));
            init.push(tensor(&bname, &[rows], &b[..rows]));
            let out = if last {
                "mean".to_string()
            } else {
                format!("h{}", l + 1)
            };
            let mut gemm = node("Gemm", &format!("fc{}", l + 1), &[&x, &wname, &bname], &out);
            gemm.attribute.push(AttributeProto {
                name: "transB".into(),
                i: 1,
                r#type: ATTRIBUTE_INT,
            });
            nodes.push(gemm);
            if !last {
                let relu = format!("{out}.relu");
                nodes.push(node("Relu", &format!("relu{}", l + 1), &[&out], &relu));
                x = relu;
            } else {
                x = out;
            }
        }
        // action = mid + half * tanh(mean), with mid and half of the env's bounds.
        let (low, high) = self.action_bounds();
        let half: Vec<f32> = (0..ad).map(|j| (0.5 * (high[j] - low[j])) as f32).collect();
        let mid: Vec<f32> = (0..ad).map(|j| (0.5 * (high[j] + low[j])) as f32).collect();
        init.push(tensor("action_half_range", &[ad], &half));
        init.push(tensor("action_mid", &[ad], &mid));
        nodes.push(node("Tanh", "squash", &[&x], "squashed"));
        nodes.push(node(
            "Mul",
            "scale",
            &["squashed", "action_half_range"],
            "scaled",
        ));
        nodes.push(node("Add", "shift", &["scaled", "action_mid"], "action"));

        let mut meta = vec![
            ("sacsim_version", env!("CARGO_PKG_VERSION").to_string()),
            ("variant", self.config().variant.name().to_string()),
            ("env_steps", self.step().to_string()),
            ("action_low", json_list(low)),
            ("action_high", json_list(high)),
        ];
        if let Some(id) = &info.env_id {
            meta.push(("env_id", id.clone()));
        }
        if let Some(names) = &info.obs_names {
            meta.push((
                "obs_names",
                serde_json::to_string(names).expect("strings serialise"),
            ));
        }
        let model = ModelProto {
            ir_version: IR_VERSION,
            opset_import: vec![OperatorSetIdProto {
                domain: String::new(),
                version: OPSET,
            }],
            producer_name: "sacsim".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            domain: String::new(),
            model_version: 1,
            doc_string: format!(
                "sacsim's deterministic SAC policy{}: action = mid + half * tanh(mean(obs))",
                info.env_id
                    .as_deref()
                    .map(|id| format!(" for {id}"))
                    .unwrap_or_default()
            ),
            graph: Some(GraphProto {
                node: nodes,
                name: "sacsim_policy".into(),
                initializer: init,
                doc_string: String::new(),
                input: vec![float_matrix("obs", "observations, one per row", od)],
                output: vec![float_matrix(
                    "action",
                    "deterministic actions in the env's bounds",
                    ad,
                )],
            }),
            metadata_props: meta
                .into_iter()
                .map(|(k, v)| StringStringEntryProto {
                    key: k.to_string(),
                    value: v,
                })
                .collect(),
        };
        model.encode_to_vec()
    }

    /// The policy's [`ExportInfo`]: its env id, and the observation's names from one copy of
    /// `spec` (the env the caller resolved for it), or else of the env its checkpoint names as
    /// the current build defines it (no names when that cannot be built, or for a factory's
    /// env).
    pub fn export_info(&self, spec: Option<&sacsim_envs::EnvSpec>) -> ExportInfo {
        let env = self.env_config();
        let built = match spec {
            Some(s) => s.make().ok(),
            None => env.and_then(|e| e.spec().and_then(|s| s.make()).ok()),
        };
        ExportInfo {
            env_id: spec.map(|s| s.id.clone()).or(env.map(|e| e.id.clone())),
            obs_names: built
                .map(|e| e.observation_names())
                .filter(|n| n.len() == self.obs_dim()),
        }
    }

    /// Writes [`Policy::to_onnx`] to `path` atomically (a temporary file beside it, then a
    /// rename), so a failed export never leaves half a model.
    pub fn export_onnx(&self, path: &Path, info: &ExportInfo) -> Result<(), SacError> {
        let bytes = self.to_onnx(info);
        let io = |e: std::io::Error| SacError::Export {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let name = path.file_name().ok_or_else(|| SacError::Export {
            path: path.to_path_buf(),
            message: "not a file name (expected a path such as policy.onnx)".into(),
        })?;
        let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
        std::fs::write(&tmp, &bytes).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::proto::*;
    use prost::Message;

    use crate::{Policy, RunConfig, SacConfig, Trainer, Variant};

    #[test]
    fn a_dynamic_dimension_encodes_as_onnx_dim_param() {
        // TensorShapeProto.Dimension { dim_param = 2 }: tag (2 << 3 | 2), length, bytes.
        let d = Dimension {
            value: Some(DimensionValue::DimParam("batch".into())),
        };
        assert_eq!(d.encode_to_vec(), b"\x12\x05batch");
        let d = Dimension {
            value: Some(DimensionValue::DimValue(3)),
        };
        assert_eq!(d.encode_to_vec(), b"\x08\x03");
    }

    /// A policy of a short Pendulum run (saved under a folder named by `tag`).
    fn pendulum_policy(tag: &str) -> Policy {
        let mut sac = SacConfig::preset_of("pendulum", Variant::Sac).unwrap();
        sac.hidden = vec![8, 6];
        sac.learning_starts = 50;
        sac.eval_interval = 0;
        let mut trainer = Trainer::new(
            RunConfig {
                env: sacsim_envs::EnvConfig::id("pendulum"),
                sac,
            },
            1,
        )
        .unwrap();
        struct Quiet;
        impl crate::Callback for Quiet {}
        trainer.run(100, &mut Quiet).unwrap();
        let dir = std::env::temp_dir().join(format!("sacsim-onnx-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let ck = trainer.save_checkpoint(&dir).unwrap();
        let policy = Policy::load_checkpoint(&ck).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        policy
    }

    #[test]
    fn the_model_is_the_actor_squash_and_scaling() {
        let policy = pendulum_policy("model");
        let bytes = policy.to_onnx(&policy.export_info(None));
        let model = ModelProto::decode(bytes.as_slice()).unwrap();
        assert_eq!((model.ir_version, model.opset_import[0].version), (8, 17));
        let g = model.graph.unwrap();
        let ops: Vec<&str> = g.node.iter().map(|n| n.op_type.as_str()).collect();
        assert_eq!(
            ops,
            ["Gemm", "Relu", "Gemm", "Relu", "Gemm", "Tanh", "Mul", "Add"]
        );
        for gemm in g.node.iter().filter(|n| n.op_type == "Gemm") {
            assert_eq!(gemm.attribute.len(), 1);
            assert_eq!(
                (gemm.attribute[0].name.as_str(), gemm.attribute[0].i),
                ("transB", 1)
            );
        }
        // Each node reads what the one before wrote; the graph ends in `action`.
        assert_eq!(g.node[0].input[0], "obs");
        for w in g.node.windows(2) {
            assert_eq!(w[1].input[0], w[0].output[0]);
        }
        assert_eq!(g.node.last().unwrap().output, ["action"]);
        let shapes: Vec<(&str, Vec<i64>)> = g
            .initializer
            .iter()
            .map(|t| (t.name.as_str(), t.dims.clone()))
            .collect();
        assert_eq!(
            shapes,
            [
                ("actor.fc1.weight", vec![8, 3]),
                ("actor.fc1.bias", vec![8]),
                ("actor.fc2.weight", vec![6, 8]),
                ("actor.fc2.bias", vec![6]),
                ("actor.fc3.weight.mean", vec![1, 6]),
                ("actor.fc3.bias.mean", vec![1]),
                ("action_half_range", vec![1]),
                ("action_mid", vec![1]),
            ]
        );
        // The weights are the checkpoint's, the last layer's mean rows only.
        let tensors = policy.tensors();
        for (t, (name, _, values)) in g.initializer.iter().zip(&tensors) {
            let n = t.dims.iter().product::<i64>() as usize;
            assert!(t.name.starts_with(name.as_str()));
            assert_eq!(t.raw_data, crate::tensors::le_bytes(&values[..n]), "{name}");
        }
        let f = |t: &TensorProto| f32::from_le_bytes(t.raw_data[..4].try_into().unwrap());
        assert_eq!((f(&g.initializer[6]), f(&g.initializer[7])), (2.0, 0.0));
        let meta: std::collections::BTreeMap<_, _> = model
            .metadata_props
            .iter()
            .map(|p| (p.key.as_str(), p.value.as_str()))
            .collect();
        assert_eq!(meta["env_id"], "pendulum");
        assert_eq!(
            meta["obs_names"],
            r#"["cos_theta","sin_theta","theta_dot"]"#
        );
        assert_eq!(
            (meta["action_low"], meta["action_high"]),
            ("[-2.0]", "[2.0]")
        );
        assert_eq!(meta["sacsim_version"], env!("CARGO_PKG_VERSION"));
    }

    #[test]
    fn a_failed_export_names_the_path_and_leaves_nothing() {
        let policy = pendulum_policy("failed");
        let dir = std::env::temp_dir().join(format!("sacsim-onnx-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let target = dir.join("missing/p.onnx");
        let e = policy
            .export_onnx(&target, &policy.export_info(None))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("missing/p.onnx: cannot write the exported policy"),
            "{e}"
        );
        assert!(!dir.exists());
    }
}
