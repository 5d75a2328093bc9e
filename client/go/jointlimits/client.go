// Package jointlimits is a thin Go client of the jointlimits gRPC service
// (proto/jointlimits/v1/jointlimits.proto): the generated stubs in package
// jointlimitsv1 plus a small Client that makes the common calls one line.
//
// Every call takes a context.Context (deadlines and cancellation are the
// caller's). Every error from the server is an *Error carrying the gRPC
// status code; status.Code(err) and errors.As work on it:
//
//	c, err := jointlimits.Dial("127.0.0.1:50051")
//	...
//	set, err := c.Get(ctx, "human_skeleton")
//	if jointlimits.Code(err) == codes.NotFound { ... }
package jointlimits

import (
	"context"
	"errors"
	"fmt"
	"os"

	"google.golang.org/grpc"
	"google.golang.org/grpc/codes"
	"google.golang.org/grpc/credentials/insecure"
	healthpb "google.golang.org/grpc/health/grpc_health_v1"
	"google.golang.org/grpc/status"
	"google.golang.org/protobuf/encoding/protojson"

	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

// Status byte bits of a FrameResult, one byte per (frame, joint): the wire
// contract's StatusBit values.
const (
	SwingOutside = byte(pb.StatusBit_STATUS_BIT_SWING_OUTSIDE) // psi > f(alpha)
	TwistOutside = byte(pb.StatusBit_STATUS_BIT_TWIST_OUTSIDE) // twist outside its range
	Renormalized = byte(pb.StatusBit_STATUS_BIT_RENORMALIZED)  // |norm - 1| > 1e-3: the input was renormalized
	InvalidInput = byte(pb.StatusBit_STATUS_BIT_INVALID_INPUT) // non-finite or (near-)zero: clamped to the rest pose
	TooFast      = byte(pb.StatusBit_STATUS_BIT_TOO_FAST)      // faster than max_speed_deg_s since the subject's previous frame
)

// DefaultMaxMessageBytes is the largest message the Client sends or receives
// unless told otherwise (the server accepts 64 MiB requests by default).
const DefaultMaxMessageBytes = 256 << 20

// Error is a failed call: the operation, the gRPC status code and the
// server's message.
type Error struct {
	Op      string     // e.g. "GetLimitSet", "Stream", "Stream batch 7"
	Code    codes.Code // the gRPC status code
	Message string     // the server's message
	err     error      // the underlying gRPC error, if any
}

func (e *Error) Error() string {
	return fmt.Sprintf("jointlimits: %s: %s: %s", e.Op, e.Code, e.Message)
}

// Unwrap returns the underlying gRPC error (nil for a rejected batch).
func (e *Error) Unwrap() error { return e.err }

// GRPCStatus lets status.Code and status.FromError see the code.
func (e *Error) GRPCStatus() *status.Status { return status.New(e.Code, e.Message) }

// Code is the gRPC code of err: codes.OK for nil, the code of an *Error (or
// any gRPC status error) anywhere in the chain, codes.Unknown otherwise.
func Code(err error) codes.Code {
	if err == nil {
		return codes.OK
	}
	var e *Error
	if errors.As(err, &e) {
		return e.Code
	}
	return status.Code(err)
}

func wrap(op string, err error) error {
	if err == nil {
		return nil
	}
	s, ok := status.FromError(err)
	if !ok {
		if errors.Is(err, context.Canceled) {
			return &Error{Op: op, Code: codes.Canceled, Message: err.Error(), err: err}
		}
		if errors.Is(err, context.DeadlineExceeded) {
			return &Error{Op: op, Code: codes.DeadlineExceeded, Message: err.Error(), err: err}
		}
		return &Error{Op: op, Code: codes.Unknown, Message: err.Error(), err: err}
	}
	return &Error{Op: op, Code: s.Code(), Message: s.Message(), err: err}
}

// BatchError is the error a streamed FrameResult carries when the server
// rejected its batch (the stream goes on), or nil.
func BatchError(r *pb.FrameResult) error {
	if r.GetError() == nil || r.GetError().GetCode() == 0 {
		return nil
	}
	return &Error{
		Op:      fmt.Sprintf("Stream batch %d", r.GetSeq()),
		Code:    codes.Code(r.GetError().GetCode()),
		Message: r.GetError().GetMessage(),
	}
}

// Client is a connection to one jointlimits server. It is safe for
// concurrent use.
type Client struct {
	conn        *grpc.ClientConn // nil when built with New
	sets        pb.LimitSetsClient
	constraints pb.ConstraintsClient
	health      healthpb.HealthClient
}

// Dial creates a client for addr (host:port). Without options the channel
// is plaintext (the server's default) with DefaultMaxMessageBytes; options
// given are appended (e.g. transport credentials). It does not wait for a
// connection: the first call does.
func Dial(addr string, opts ...grpc.DialOption) (*Client, error) {
	if addr == "" {
		return nil, &Error{Op: "Dial", Code: codes.InvalidArgument, Message: "empty address (want host:port)"}
	}
	all := []grpc.DialOption{
		grpc.WithTransportCredentials(insecure.NewCredentials()),
		grpc.WithDefaultCallOptions(
			grpc.MaxCallRecvMsgSize(DefaultMaxMessageBytes),
			grpc.MaxCallSendMsgSize(DefaultMaxMessageBytes)),
	}
	all = append(all, opts...)
	conn, err := grpc.NewClient(addr, all...)
	if err != nil {
		return nil, wrap("Dial", err)
	}
	c := New(conn)
	c.conn = conn
	return c, nil
}

// New makes a client on an existing connection (which the caller closes).
func New(conn grpc.ClientConnInterface) *Client {
	return &Client{
		sets:        pb.NewLimitSetsClient(conn),
		constraints: pb.NewConstraintsClient(conn),
		health:      healthpb.NewHealthClient(conn),
	}
}

// Close closes the connection Dial made (a no-op for New).
func (c *Client) Close() error {
	if c.conn == nil {
		return nil
	}
	return c.conn.Close()
}

// Put creates or replaces a set and returns it as stored, with its new
// version. A nonzero expectedVersion makes it a compare-and-swap
// (codes.FailedPrecondition on mismatch).
func (c *Client) Put(ctx context.Context, set *pb.LimitSet, expectedVersion uint64) (*pb.LimitSet, error) {
	r, err := c.sets.PutLimitSet(ctx, &pb.PutLimitSetRequest{LimitSet: set, ExpectedVersion: expectedVersion})
	return r, wrap("PutLimitSet", err)
}

// Get reads a set (codes.NotFound if there is none).
func (c *Client) Get(ctx context.Context, name string) (*pb.LimitSet, error) {
	r, err := c.sets.GetLimitSet(ctx, &pb.GetLimitSetRequest{Name: name})
	return r, wrap("GetLimitSet", err)
}

// List returns every stored set, sorted by name.
func (c *Client) List(ctx context.Context) ([]*pb.LimitSet, error) {
	r, err := c.sets.ListLimitSets(ctx, &pb.ListLimitSetsRequest{})
	if err != nil {
		return nil, wrap("ListLimitSets", err)
	}
	return r.GetLimitSets(), nil
}

// Delete deletes a set and returns the version it had. A nonzero
// expectedVersion makes it conditional.
func (c *Client) Delete(ctx context.Context, name string, expectedVersion uint64) (uint64, error) {
	r, err := c.sets.DeleteLimitSet(ctx, &pb.DeleteLimitSetRequest{Name: name, ExpectedVersion: expectedVersion})
	if err != nil {
		return 0, wrap("DeleteLimitSet", err)
	}
	return r.GetDeletedVersion(), nil
}

// EvaluateOptions says what Evaluate computes besides the status bytes.
type EvaluateOptions struct {
	Clamp        bool          // also return the clamped rotations
	Projection   pb.Projection // how an outside rotation is pulled back
	ReportExcess bool          // also return the swing and twist excess (degrees), and the speed excess with FrameTimeUs
	// Subject names whose frames these are: a Stream keeps the speed rule's
	// history per limit set and subject.
	Subject string
	// FrameTimeUs holds one timestamp per frame, microseconds, increasing
	// within the subject: it turns the speed rule on (nil: checked without).
	FrameTimeUs []int64
}

// NewBatch builds a FrameBatch for set from frames x joints x 4 floats
// (x, y, z, w), joints in the set's order.
func NewBatch(set string, frames uint32, rotations []float32, opts EvaluateOptions) *pb.FrameBatch {
	return &pb.FrameBatch{
		LimitSet:     set,
		FrameCount:   frames,
		Rotations:    rotations,
		Clamp:        opts.Clamp,
		Projection:   opts.Projection,
		ReportExcess: opts.ReportExcess,
		Subject:      opts.Subject,
		FrameTimeUs:  opts.FrameTimeUs,
	}
}

// Evaluate sends one batch (codes.NotFound for an unknown set,
// codes.InvalidArgument for a rotations length other than frames x joints x 4).
func (c *Client) Evaluate(ctx context.Context, batch *pb.FrameBatch) (*pb.FrameResult, error) {
	r, err := c.constraints.Evaluate(ctx, batch)
	return r, wrap("Evaluate", err)
}

// EvaluateRotations evaluates frames x joints x 4 floats against set.
func (c *Client) EvaluateRotations(ctx context.Context, set string, frames uint32, rotations []float32, opts EvaluateOptions) (*pb.FrameResult, error) {
	return c.Evaluate(ctx, NewBatch(set, frames, rotations, opts))
}

// Health asks grpc.health.v1 about service ("" is the whole server).
func (c *Client) Health(ctx context.Context, service string) (healthpb.HealthCheckResponse_ServingStatus, error) {
	r, err := c.health.Check(ctx, &healthpb.HealthCheckRequest{Service: service})
	if err != nil {
		return healthpb.HealthCheckResponse_UNKNOWN, wrap("Health.Check", err)
	}
	return r.GetStatus(), nil
}

// ParseLimitSetJSON parses the protobuf JSON mapping of LimitSet (the file
// format of the server's store, the examples and the CLI). Unknown fields
// are an error.
func ParseLimitSetJSON(data []byte) (*pb.LimitSet, error) {
	set := &pb.LimitSet{}
	if err := protojson.Unmarshal(data, set); err != nil {
		return nil, fmt.Errorf("jointlimits: not a LimitSet in protobuf JSON: %w", err)
	}
	return set, nil
}

// ReadLimitSetFile reads and parses a limit-set file.
func ReadLimitSetFile(path string) (*pb.LimitSet, error) {
	data, err := os.ReadFile(path)
	if err != nil {
		return nil, fmt.Errorf("jointlimits: %w", err)
	}
	set, err := ParseLimitSetJSON(data)
	if err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	return set, nil
}

// LimitSetJSON is the protobuf JSON of a set, indented.
func LimitSetJSON(set *pb.LimitSet) ([]byte, error) {
	return protojson.MarshalOptions{Multiline: true, Indent: "  "}.Marshal(set)
}
