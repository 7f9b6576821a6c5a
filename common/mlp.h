// Multi-layer perceptron on Eigen with hand-written batched forward and
// backward passes. Parameters live in one flat vector (layer by layer: W as
// an in x out row-major matrix, then b), so optimizers, checkpoints and the
// wire see a single span. Templated on the scalar: float for training,
// double for finite-difference tests.
//
// An Mlp owns its parameters. Forward/Backward are const and write only to
// the caller's Workspace, so one Mlp may serve several threads, each with its
// own Workspace, as long as nobody changes the parameters meanwhile.
#ifndef SHRINKRL_COMMON_MLP_H_
#define SHRINKRL_COMMON_MLP_H_

#include <Eigen/Dense>
#include <cmath>
#include <span>
#include <vector>

#include "common/check.h"
#include "common/gemm.h"
#include "common/random.h"

namespace shrinkrl {

enum class Activation { kTanh, kRelu };

template <typename Scalar>
using RowMatrix =
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename Scalar>
using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

template <typename Scalar>
class Mlp {
 public:
  using Matrix = RowMatrix<Scalar>;
  using MatrixMap = Eigen::Map<Matrix>;
  using ConstMatrixMap = Eigen::Map<const Matrix>;
  using RowVectorMap = Eigen::Map<Eigen::Matrix<Scalar, 1, Eigen::Dynamic>>;
  using ConstRowVectorMap =
      Eigen::Map<const Eigen::Matrix<Scalar, 1, Eigen::Dynamic>>;

  // Activations of one forward pass, kept for the backward pass.
  // layer_outputs[0] is the input; layer_outputs[l + 1] the output of layer l
  // (after its activation; the last layer is linear).
  struct Workspace {
    std::vector<Matrix> layer_outputs;
    Matrix delta;  // Scratch for the backward pass.
    Matrix delta_next;
    const Matrix& output() const { return layer_outputs.back(); }
  };

  // `sizes` = {in, hidden..., out}; hidden layers use `hidden`, the output
  // layer is linear. Parameters start at zero; call OrthogonalInit.
  Mlp(std::vector<int> sizes, Activation hidden)
      : sizes_(std::move(sizes)), hidden_(hidden) {
    SHRINKRL_CHECK(sizes_.size() >= 2, "an MLP needs input and output sizes");
    int offset = 0;
    for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
      weight_offsets_.push_back(offset);
      offset += sizes_[l] * sizes_[l + 1];
      bias_offsets_.push_back(offset);
      offset += sizes_[l + 1];
    }
    params_.setZero(offset);
  }

  int num_layers() const { return static_cast<int>(sizes_.size()) - 1; }
  int input_dim() const { return sizes_.front(); }
  int output_dim() const { return sizes_.back(); }
  const std::vector<int>& sizes() const { return sizes_; }
  Activation hidden_activation() const { return hidden_; }
  int num_params() const { return static_cast<int>(params_.size()); }

  Vector<Scalar>& params() { return params_; }
  const Vector<Scalar>& params() const { return params_; }

  // Offset and size in the flat vector of layer l's weights and bias.
  int weight_offset(int l) const { return weight_offsets_[l]; }
  int bias_offset(int l) const { return bias_offsets_[l]; }

  ConstMatrixMap weight(int l) const {
    return ConstMatrixMap(weight_data(l), sizes_[l], sizes_[l + 1]);
  }
  MatrixMap weight(int l) {
    return MatrixMap(params_.data() + weight_offsets_[l], sizes_[l],
                     sizes_[l + 1]);
  }
  ConstRowVectorMap bias(int l) const {
    return ConstRowVectorMap(params_.data() + bias_offsets_[l], sizes_[l + 1]);
  }

  // Orthogonal weights (gain `hidden_gain` for hidden layers, `output_gain`
  // for the last), zero biases.
  void OrthogonalInit(Rng& rng, double hidden_gain, double output_gain) {
    for (int l = 0; l < num_layers(); ++l) {
      const double gain = l + 1 == num_layers() ? output_gain : hidden_gain;
      const int rows = sizes_[l], cols = sizes_[l + 1];
      const int big = std::max(rows, cols), small = std::min(rows, cols);
      Eigen::MatrixXd gaussian(big, small);
      for (int i = 0; i < big; ++i) {
        for (int j = 0; j < small; ++j) gaussian(i, j) = rng.Normal();
      }
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian);
      Eigen::MatrixXd q =
          qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
      // Sign fix so the distribution is uniform (Haar) over orthogonal maps.
      const Eigen::MatrixXd r = qr.matrixQR();
      for (int j = 0; j < small; ++j) {
        if (r(j, j) < 0) q.col(j) *= -1.0;
      }
      const Eigen::MatrixXd w =
          rows >= cols ? q : Eigen::MatrixXd(q.transpose());
      weight(l) = (gain * w).template cast<Scalar>();
      params_.segment(bias_offsets_[l], cols).setZero();
    }
  }

  // Forward pass over a batch (one sample per row of `input`).
  void Forward(const Eigen::Ref<const Matrix>& input, Workspace* ws) const {
    SHRINKRL_CHECK(input.cols() == input_dim(), "input width != MLP input");
    ws->layer_outputs.resize(sizes_.size());
    ws->layer_outputs[0] = input;
    const int n = static_cast<int>(input.rows());
    for (int l = 0; l < num_layers(); ++l) {
      Matrix& out = ws->layer_outputs[l + 1];
      out.resize(n, sizes_[l + 1]);
      Gemm(false, false, n, sizes_[l + 1], sizes_[l],
           ws->layer_outputs[l].data(), sizes_[l], weight_data(l),
           sizes_[l + 1], Scalar(0), out.data(), sizes_[l + 1]);
      out.rowwise() += bias(l);
      if (l + 1 < num_layers()) ApplyActivation(&out);
    }
  }

  // Backward pass for rows [row_begin, row_begin + rows) of the last Forward:
  // given dLoss/dOutput for those rows (`grad_output`, rows x out), ADDS
  // dLoss/dParams to `grad_params` (size num_params). Row blocks let a caller
  // get per-sub-batch gradients from one forward pass.
  void Backward(Workspace* ws, int row_begin, int rows,
                const Eigen::Ref<const Matrix>& grad_output,
                Eigen::Ref<Vector<Scalar>> grad_params) const {
    SHRINKRL_CHECK(grad_params.size() == num_params(), "gradient size");
    SHRINKRL_CHECK(
        grad_output.rows() == rows && grad_output.cols() == output_dim(),
        "grad_output shape");
    ws->delta = grad_output;
    for (int l = num_layers() - 1; l >= 0; --l) {
      const auto input = ws->layer_outputs[l].middleRows(row_begin, rows);
      // dW += input^T delta.
      Gemm(true, false, sizes_[l], sizes_[l + 1], rows, input.data(), sizes_[l],
           ws->delta.data(), sizes_[l + 1], Scalar(1),
           grad_params.data() + weight_offsets_[l], sizes_[l + 1]);
      RowVectorMap(grad_params.data() + bias_offsets_[l], sizes_[l + 1]) +=
          ws->delta.colwise().sum();
      if (l == 0) break;
      // delta_next = delta W^T.
      ws->delta_next.resize(rows, sizes_[l]);
      Gemm(false, true, rows, sizes_[l], sizes_[l + 1], ws->delta.data(),
           sizes_[l + 1], weight_data(l), sizes_[l + 1], Scalar(0),
           ws->delta_next.data(), sizes_[l]);
      ApplyActivationDerivative(input, &ws->delta_next);
      std::swap(ws->delta, ws->delta_next);
    }
  }

 private:
  const Scalar* weight_data(int l) const {
    return params_.data() + weight_offsets_[l];
  }

  void ApplyActivation(Matrix* x) const {
    if (hidden_ == Activation::kTanh) {
      *x = x->array().tanh();
    } else {
      *x = x->array().max(Scalar(0));
    }
  }

  // delta *= f'(pre-activation), written in terms of the activation output h.
  template <typename Derived>
  void ApplyActivationDerivative(const Eigen::MatrixBase<Derived>& h,
                                 Matrix* delta) const {
    if (hidden_ == Activation::kTanh) {
      delta->array() *= (Scalar(1) - h.array().square());
    } else {
      // A select, not a product with the cast mask: Eigen vectorizes it.
      delta->array() =
          (h.array() > Scalar(0)).select(delta->array(), Scalar(0));
    }
  }

  std::vector<int> sizes_;
  Activation hidden_;
  std::vector<int> weight_offsets_;
  std::vector<int> bias_offsets_;
  Vector<Scalar> params_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_MLP_H_
