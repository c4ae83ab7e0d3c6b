//! Copying textures back to the CPU (rows padded to wgpu's 256-byte alignment), for the raster
//! frame and the bake's ID pass alike. Every map is checked: a failed map is an error, never a
//! buffer of stale zeros.

use crate::error::{Error, Result};

use super::GpuContext;

/// A texture copy recorded into an encoder, to be read once the encoder is submitted.
pub struct PendingReadback {
    buffer: wgpu::Buffer,
    row_bytes: u32,
    padded_row_bytes: u32,
    rows: u32,
}

impl PendingReadback {
    /// Records a copy of one layer of `texture` (texels of `bytes_per_pixel`) into `enc`.
    pub fn record(
        device: &wgpu::Device,
        enc: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        layer: u32,
        bytes_per_pixel: u32,
    ) -> PendingReadback {
        let (w, h) = (texture.width(), texture.height());
        let row_bytes = w * bytes_per_pixel;
        let padded_row_bytes =
            row_bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (padded_row_bytes * h) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: layer },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row_bytes),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
        PendingReadback { buffer, row_bytes, padded_row_bytes, rows: h }
    }

    /// Maps the buffer (after the copy's submission) and returns the rows without padding.
    pub fn finish(self, ctx: &GpuContext) -> Result<Vec<u8>> {
        let (row_bytes, padded, rows) = (self.row_bytes as usize, self.padded_row_bytes as usize, self.rows as usize);
        mapped(ctx, &self.buffer, self.buffer.size(), |data| {
            let mut out = Vec::with_capacity(row_bytes * rows);
            for y in 0..rows {
                out.extend_from_slice(&data[y * padded..y * padded + row_bytes]);
            }
            out
        })
    }
}

/// Maps the first `bytes` of `buffer` (MAP_READ, its copy submitted), reads them through `read`
/// and unmaps it.
fn mapped<T>(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: u64, read: impl FnOnce(&[u8]) -> T) -> Result<T> {
    let slice = buffer.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait();
    rx.recv()
        .map_err(|_| Error::Gpu("readback: the device dropped the map request".into()))?
        .map_err(|e| Error::Gpu(format!("readback failed: {e}")))?;
    let data = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("readback map: {e:?}")))?;
    let out = read(&data);
    drop(data);
    buffer.unmap();
    Ok(out)
}

/// The first `bytes` of a MAP_READ `buffer` whose copy was submitted.
pub fn read_buffer(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>> {
    mapped(ctx, buffer, bytes, |data| data.to_vec())
}

/// Reads one layer of a 2-D (array) texture with `bytes_per_pixel`-sized texels.
pub fn read_texture_layer(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    layer: u32,
    bytes_per_pixel: u32,
) -> Result<Vec<u8>> {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    let pending = PendingReadback::record(&ctx.device, &mut enc, texture, layer, bytes_per_pixel);
    ctx.queue.submit([enc.finish()]);
    pending.finish(ctx)
}
