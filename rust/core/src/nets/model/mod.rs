//! The networks as trainable candle graphs: building blocks (layers, the named parameter
//! store, the pair block) and the models made of them (PointNet encoder, MetaHandleNet,
//! DeformNet, the generator that joins them, the discriminator).

pub mod deform_net;
pub mod discriminator;
pub mod generator;
pub mod handle_layout;
pub mod layers;
pub mod metahandle_net;
pub mod pair_block;
pub mod param_store;
pub mod pointnet;
